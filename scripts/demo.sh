#!/usr/bin/env bash
# Fresh machine to the main job: install dependencies, build, analyse the bundled samples.
#  1. the RealSense-style frame with the built-in detector: detect, locate, cluster, map, plan;
#  2. the same frame and the ZED-style organized PCD with their truth boxes as detections,
#     so the fitted centres can be compared with truth.json.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
pomona="$root/build/apps/pomona"
samples="$root/data/samples"
mkdir -p "$root/out"
"$pomona" analyze "$samples/d415_orchard" --out "$root/out/d415_orchard.results.json" --map-out "$root/out/d415_orchard.ot"
"$pomona" analyze "$samples/d415_orchard" --detections "$samples/d415_orchard/detections.json" \
  --out "$root/out/d415_orchard.truthboxes.results.json"
"$pomona" analyze "$samples/zed2_orchard.pcd" --detections "$samples/zed2_orchard.detections.json" \
  --out "$root/out/zed2_orchard.truthboxes.results.json"
echo "results in $root/out/ (truth: $samples/d415_orchard/truth.json, $samples/zed2_orchard.truth.json)"
