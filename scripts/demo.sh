#!/usr/bin/env bash
# Fresh machine to the main job: install dependencies, build, analyse the bundled samples.
#  1. every sample (the RealSense-style frame directory and the ZED-style organized PCD) with
#     the built-in detector, as a batch: results JSON, fruits CSV, annotated images, the HTML
#     report and a PLY of the fitted apples;
#  2. each sample with its truth boxes as detections, so the fitted centres can be compared
#     with truth.json, and the RealSense frame's obstacle octree.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
pomona="$root/build/apps/pomona"
samples="$root/data/samples"
out="$root/out"
mkdir -p "$out"
"$pomona" analyze "$samples" --out "$out/results.json" --csv "$out/fruits.csv" --images "$out/images" \
  --report "$out/report.html" --ply "$out/apples.ply"
"$pomona" analyze "$samples/d415_orchard" --detections "$samples/d415_orchard/detections.json" \
  --out "$out/d415_orchard.truthboxes.results.json" --map-out "$out/d415_orchard.ot"
"$pomona" analyze "$samples/zed2_orchard.pcd" --detections "$samples/zed2_orchard.detections.json" \
  --out "$out/zed2_orchard.truthboxes.results.json"
echo
echo "report: $out/report.html (open it in a browser; annotated images in $out/images/)"
echo "results: $out/results.json, $out/fruits.csv, $out/apples.ply"
echo "truth: $samples/d415_orchard/truth.json, $samples/zed2_orchard.truth.json"
