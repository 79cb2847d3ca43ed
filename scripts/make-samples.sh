#!/usr/bin/env bash
# Regenerates data/samples/ with the built `pomona` (deterministic: same bytes every run).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${POMONA_BIN:-$root/build/apps/pomona}
out=$root/data/samples
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
# A RealSense-style RGB-D frame directory.
"$bin" synth --seed 1 --camera realsense-d415 --apples 12 --distance 0.5 1.2 --occlusion 0.6 --out "$tmp/d415"
rm -rf "$out/d415_orchard" && mkdir -p "$out/d415_orchard"
cp "$tmp/d415"/{color.png,depth.png,intrinsics.yaml,truth.json,detections.json} "$out/d415_orchard/"
# A ZED-style organized XYZRGB cloud (VGA mode keeps it small).
"$bin" synth --seed 7 --camera zed2-vga --apples 15 --distance 0.5 1.5 --occlusion 0.5 --out "$tmp/zed"
cp "$tmp/zed/cloud.pcd" "$out/zed2_orchard.pcd"
cp "$tmp/zed/truth.json" "$out/zed2_orchard.truth.json"
cp "$tmp/zed/detections.json" "$out/zed2_orchard.detections.json"
echo "samples written to $out"
