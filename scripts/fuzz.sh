#!/bin/bash
# Builds the libFuzzer harnesses (tests/fuzz, the fuzz preset: clang, ASan + UBSan) and runs each
# for SECONDS (default 60) from its seed corpus (tests/fuzz/corpus/<name>; the LAS seeds are cut
# from tests/data/real/ here, tests/fuzz/make_las_seeds.py), then prints one JSON
# line per harness: executions, coverage (libFuzzer's cov: edges, ft: features), corpus size and
# crashes. A crash, leak, sanitizer report or timeout fails the run; its input is kept in
# build/fuzz/findings/<name>/ to reproduce with `build/fuzz/tests/fuzz/fuzz_<name> FILE`.
#   scripts/fuzz.sh [SECONDS] [NAME...]      e.g. scripts/fuzz.sh 60 las cube
# or, once built, `cd build/fuzz && ctest -L fuzz` (60 s each).
# The cube harness edits a valid cube made here with the release build's `photongate simulate`
# (tests/fuzz/tiny_cube.json), so a release build must exist (scripts/test.sh makes one).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(las config trajectory obj cube)

if [ -z "${PHOTONGATE_FUZZ_NO_BUILD:-}" ]; then  # set by ctest, which has built them
    cmake --preset fuzz >/dev/null
    cmake --build --preset fuzz --target fuzzers
fi

release=build/release/apps/photongate
export ASAN_OPTIONS=alloc_dealloc_mismatch=0:detect_leaks=1
export UBSAN_OPTIONS=print_stacktrace=1

status=0
for n in "${names[@]}"; do
    work="build/fuzz/run/$n"  # one per harness: ctest -L fuzz may run them side by side
    rm -rf "$work" && mkdir -p "$work"
    if [ "$n" = cube ]; then
        [ -x "$release" ] || { echo "fuzz.sh: $release is missing: build the release preset first" >&2; exit 2; }
        "$release" simulate tests/fuzz/tiny_cube.json -o "$work/tiny_cube.h5" --quiet --overwrite
        export PHOTONGATE_FUZZ_CUBE="$PWD/$work/tiny_cube.h5"
    fi
    corpus="$work/corpus"
    rm -rf "build/fuzz/findings/$n"  # what this run finds, not an earlier run's
    mkdir -p "$corpus" "build/fuzz/findings/$n"
    if [ -d "tests/fuzz/corpus/$n" ]; then cp tests/fuzz/corpus/"$n"/* "$corpus"/; fi
    [ "$n" = cube ] && head -c 64 /dev/urandom >"$corpus/random_edits"
    [ "$n" = las ] && /usr/bin/python3 tests/fuzz/make_las_seeds.py "$corpus"
    log="$work/$n.log"
    rc=0
    TMPDIR="$work" "build/fuzz/tests/fuzz/fuzz_$n" "$corpus" -max_total_time="$seconds" \
        -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 -max_len=65536 -print_final_stats=1 \
        -artifact_prefix="build/fuzz/findings/$n/" >"$log" 2>&1 || rc=$?
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
    last=$(grep -E '^#[0-9]+' "$log" | tail -1)
    cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*' || echo 0)
    ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*' || echo 0)
    units=$(echo "$last" | grep -o 'corp: [0-9]*' | grep -o '[0-9]*$' || echo 0)
    crashes=$(ls "build/fuzz/findings/$n" | wc -l)
    echo "{\"fuzzer\": \"$n\", \"seconds\": $seconds, \"execs\": ${execs:-0}, \"cov\": ${cov:-0}, \"ft\": ${ft:-0}, \"corpus\": ${units:-0}, \"exit\": $rc, \"findings\": $crashes}"
    if [ "$rc" -ne 0 ]; then
        status=1
        grep -E "ERROR|SUMMARY|runtime error|==[0-9]+==" "$log" | head -20 >&2 || true
    fi
done
exit $status
