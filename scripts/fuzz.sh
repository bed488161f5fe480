#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, ASan + UBSan) in build-fuzz/ and runs each one.
#
#   bash scripts/fuzz.sh                 # every harness for 60 s
#   bash scripts/fuzz.sh 1800            # every harness for 30 minutes, one after another
#   bash scripts/fuzz.sh 1800 obj_reader # one harness (scene_parser, obj_reader, ply_reader)
#   FUZZ_JOBS=3 bash scripts/fuzz.sh 1800 # all harnesses at once, in the background of each other
#
# Each harness starts from its committed seed corpus in fuzz/corpus/NAME and keeps what it
# learns in build-fuzz/corpus/NAME (not committed). A crash, a sanitizer report, a timeout
# (FUZZ_TIMEOUT seconds for one input, default 60: generous, since a loaded machine starves a
# niced fuzzer and every input here takes well under a second) or more than FUZZ_RSS_MB (default 2048) of
# memory stops the harness, leaves the input as build-fuzz/crash-* / timeout-* / oom-*, and
# makes the script exit non-zero. The summary line of each run gives its executions.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
seconds="${1:-60}"
shift || true
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(scene_parser obj_reader ply_reader)

if ! command -v clang++ >/dev/null 2>&1; then
    echo "penumbra fuzz: clang++ is not installed (apt-get install clang libclang-rt-14-dev)" >&2
    exit 1
fi
if [ ! -f build-fuzz/build.ninja ]; then
    CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DPENUMBRA_FUZZ=ON >/dev/null
fi
targets=()
for n in "${names[@]}"; do targets+=("fuzz_$n"); done
cmake --build build-fuzz -j "${FUZZ_BUILD_JOBS:-2}" --target "${targets[@]}"

run_one() {
    local n="$1"
    mkdir -p "build-fuzz/corpus/$n"
    local rc=0
    ./build-fuzz/fuzz/"fuzz_$n" -max_total_time="$seconds" -timeout="${FUZZ_TIMEOUT:-60}" \
        -rss_limit_mb="${FUZZ_RSS_MB:-2048}" -max_len="${FUZZ_MAX_LEN:-65536}" \
        -artifact_prefix="build-fuzz/$n-" -print_final_stats=1 \
        "build-fuzz/corpus/$n" "fuzz/corpus/$n" >"build-fuzz/$n.log" 2>&1 || rc=$?
    local execs
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build-fuzz/$n.log" | grep -o '[0-9]*$' || echo "?")
    if [ $rc -eq 0 ]; then
        echo "penumbra fuzz: $n: $execs executions in ${seconds} s, no finding (log build-fuzz/$n.log)"
    else
        echo "penumbra fuzz: $n: FINDING after $execs executions; see build-fuzz/$n.log" >&2
        grep -m3 -E 'ERROR|runtime error|Test unit written' "build-fuzz/$n.log" >&2 || true
    fi
    return $rc
}

status=0
if [ "${FUZZ_JOBS:-1}" -gt 1 ]; then
    pids=()
    for n in "${names[@]}"; do
        run_one "$n" &
        pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p" || status=1; done
else
    for n in "${names[@]}"; do run_one "$n" || status=1; done
fi
exit $status
