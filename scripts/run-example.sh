#!/usr/bin/env bash
# The README's main job: install the Debian packages, build, simulate the bundled hills
# example (synthetic DEM, scanning platform), run a Geiger-mode detector on it, and print both
# summaries.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out
build/release/apps/photongate simulate examples/hills/scene.json -o out/hills_cube.h5 --overwrite
build/release/apps/photongate info out/hills_cube.h5
build/release/apps/photongate detect out/hills_cube.h5 --detector examples/detectors/gmapd_32x32.json \
    -o out/hills_detections.h5 --overwrite
build/release/apps/photongate info out/hills_detections.h5
