#!/usr/bin/env bash
# The README's main job, the default demo: install the Debian packages, build, then run the whole
# pipeline (photongate run) on examples/demo - two overlapping flight lines over synthetic hills
# with box buildings - once with the linear-mode waveform receiver and once with the Geiger-mode
# array. Both runs share one stage cache, so the second one re-uses the first one's simulation.
# Ends with the accuracy summary of each and its report page, out/demo/*/report.html.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
pg=build/release/apps/photongate
mkdir -p out/demo
$pg run examples/demo/pipeline_linear.json -o out/demo/linear --cache out/demo/cache | tee out/demo/linear.txt
$pg run examples/demo/pipeline_geiger.json -o out/demo/geiger --cache out/demo/cache | tee out/demo/geiger.txt
echo
echo "== demo summary =="
for d in linear geiger; do
  echo "$d: $(grep '^DEM vs truth' out/demo/$d.txt)"
  echo "   report page: out/demo/$d/report.html (pictures in out/demo/$d/report/, manifest out/demo/$d/manifest.json)"
done
