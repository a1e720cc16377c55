#!/usr/bin/env bash
# The README's main job: install the Debian packages, build, simulate the bundled hills
# example (synthetic DEM, scanning platform) and print the cube's summary.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out
build/release/apps/photongate simulate examples/hills/scene.json -o out/hills_cube.h5 --overwrite
build/release/apps/photongate info out/hills_cube.h5
