#!/usr/bin/env bash
# Builds penumbra with AddressSanitizer and UndefinedBehaviorSanitizer in build-sanitize/ and
# runs the whole test suite there. Any report fails the run (UBSan does not recover; ASan stops
# at the first error). Slower than the Release suite (about 3-4x); not part of scripts/test.sh.
#
#   bash scripts/sanitize.sh            # configure, build, run every test
#   bash scripts/sanitize.sh -R Harden  # extra arguments go to ctest
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh >/dev/null   # the packages (and a Release tree, which the tests do not use)
cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPENUMBRA_SANITIZE=ON \
    >/dev/null
cmake --build build-sanitize -j "$(nproc)"
# Leak checking is off: this run is for memory errors and undefined behaviour.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-sanitize --output-on-failure -j "$(nproc)" --timeout 1800 "$@"
echo "penumbra sanitize: the suite passed under ASan and UBSan" >&2
