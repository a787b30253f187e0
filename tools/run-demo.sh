#!/usr/bin/env bash
# Installs what is missing, configures, builds and runs the main job on its
# built-in default. The README's first command.
#   tools/run-demo.sh        -> results in out/
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset default
cmake --build --preset default -j "$(nproc)"
mkdir -p out
# The main job: render the bundled Middlebury "cones" scene with every depth cue,
# focused on the cones in front (their ground-truth disparity is about 45-50 px).
# The input is the dense ground truth, so the outline refinement is relaxed
# (epsilon 0.5: no speckle; docs/ALGORITHM.md).
scene=tests/data/middlebury2003/cones
./build/tools/render/depthcue-render \
  --left "$scene/im2.png" --disparity "$scene/disp2.png" --disparity-scale 4 --missing 0 \
  --focus-disparity 45 --epsilon 0.5 --backend auto \
  --out out/cones_enhanced.png --out-disparity out/cones_refined.pfm --compare out/cones_compare.png
echo "demo: wrote out/cones_enhanced.png, out/cones_refined.pfm (+ preview), out/cones_compare.png"
