#!/usr/bin/env bash
# Fresh machine to the main job: install dependencies, build, analyse the bundled samples.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
pomona="$root/build/apps/pomona"
mkdir -p "$root/out"
"$pomona" analyze "$root/data/samples/d415_orchard" \
  --detections "$root/data/samples/d415_orchard/detections.json" --out "$root/out/d415_orchard.results.json"
"$pomona" analyze "$root/data/samples/zed2_orchard.pcd" \
  --detections "$root/data/samples/zed2_orchard.detections.json" --out "$root/out/zed2_orchard.results.json"
