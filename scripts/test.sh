#!/usr/bin/env bash
# Fresh machine to passing tests: install dependencies, build, run the whole suite.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j "${POMONA_JOBS:-2}"
