#!/usr/bin/env bash
# Builds penumbra and runs the whole test suite, then (when clang with libFuzzer is installed)
# each fuzz harness for a few seconds from its committed seed corpus (scripts/fuzz.sh).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
if command -v clang++ >/dev/null 2>&1 &&
    ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
    # About 20 s in all: 7 s a harness, one after another.
    FUZZ_BUILD_JOBS="$(nproc)" bash scripts/fuzz.sh "${PENUMBRA_FUZZ_SMOKE_SECONDS:-7}"
else
    echo "penumbra test: clang++ with libFuzzer not found; fuzz smoke skipped" \
        "(apt-get install clang libclang-rt-14-dev to run it)" >&2
fi
