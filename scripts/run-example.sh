#!/usr/bin/env bash
# The README's main job: install the Debian packages, build, and run the example survey through
# every stage that exists so far: simulate (two flight lines over the synthetic hills) → detect
# (linear-mode waveform digitizer) → points (LAS, noise filter, ground classification) → dem →
# compare against the true DEM.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
pg=build/release/apps/photongate
mkdir -p out
$pg simulate examples/survey/scene.json -o out/survey_cube.h5 --photons 5000 --overwrite
$pg info out/survey_cube.h5 --max-pulses 3
$pg detect out/survey_cube.h5 --detector examples/detectors/linear_waveform.json -o out/survey_detections.h5 --overwrite
$pg info out/survey_detections.h5
$pg points out/survey_detections.h5 -o out/survey_points.las --overwrite \
    --denoise-radius 1.5 --denoise-min-neighbors 3 --ground
$pg dem out/survey_points.las -o out/survey_dem.tif --resolution-m 2 --overwrite
$pg compare out/survey_dem.tif --truth examples/hills/hills_dem.tif -o out/survey_report --overwrite
echo "outputs in out/: cube, detections, LAS, DEM and out/survey_report/ (report.json, error map and histogram PNGs)"
