#!/usr/bin/env bash
# Installs every Debian package Pomona needs (idempotent: installs only what is missing).
#   scripts/install-deps.sh           build, run and test
#   scripts/install-deps.sh --train   also the Python stack that trains the built-in detector
#   scripts/install-deps.sh --sanitize  also clang + libFuzzer (sanitizer tests, fuzzing)
set -euo pipefail
packages=(
  build-essential cmake pkg-config
  libeigen3-dev libpcl-dev libopencv-dev libopencv-contrib-dev libceres-dev liboctomap-dev
  nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-onnx
  python3-dev pybind11-dev python3-pytest
  chromium parallel  # the report's browser test; the sharded batch recipe (docs/batch.md)
)
case "${1:-}" in
  --train) packages+=(python3-torch python3-opencv) ;;
  --sanitize) packages+=(clang libclang-rt-14-dev) ;;
esac
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO=sudo
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
