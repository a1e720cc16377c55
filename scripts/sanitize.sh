#!/usr/bin/env bash
# AddressSanitizer + UBSan (the asan preset: -O1 -g, PG_DCHECK on, leak checking with
# tests/sanitizers/lsan.supp). With no argument, the fast subset CI runs: the core and detector
# libraries and their unit tests (~5 min to build on 2 cores). With `all`, every test target
# and every test but the Python module's (~40 min to build, ~9 min to run: docs/reliability.md).
#   scripts/sanitize.sh [all] [ctest arguments with all; gtest arguments without]
set -euo pipefail
cd "$(dirname "$0")/.."
scope=fast
if [ "${1:-}" = all ]; then scope=all; shift; fi
cmake --preset asan >/dev/null
if [ "$scope" = all ]; then
    cmake --build --preset asan
    exec ctest --preset asan -j2 --timeout 1500 "$@"
fi
cmake --build --preset asan --target unit_core_tests unit_detect_tests
# The two executables themselves, not ctest -L unit, which would also run any older unit
# binaries left in build/asan by an earlier `all`.
export ASAN_OPTIONS=alloc_dealloc_mismatch=0 LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp
build/asan/tests/unit_core_tests "$@"
build/asan/tests/unit_detect_tests "$@"
