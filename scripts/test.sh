#!/usr/bin/env bash
# Installs the Debian packages, builds, and runs the whole test suite (unit, physics,
# integration). Benchmarks are not part of it (see docs/performance.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
ctest --preset release -j2 "$@"
