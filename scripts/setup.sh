#!/usr/bin/env bash
# Installs the Debian packages mocast needs, and does nothing when all are there.
# Usage: scripts/setup.sh            (build + test dependencies, viewer, Xvfb for viewer tests,
#                                    emscripten and chromium for the web viewer and its browser test;
#                                    its JavaScript comes from npm at build time, web/fetch_npm.sh)
set -euo pipefail

packages=(
  build-essential cmake pkg-config git xz-utils iproute2
  libeigen3-dev libspectra-dev libboost-dev libprotobuf-dev protobuf-compiler
  libopenmesh-dev libglfw3-dev libglm-dev catch2 libimgui-dev libstb-dev libtinygltf-dev
  nlohmann-json3-dev libzstd-dev liblzma-dev libcli11-dev libdraco-dev libmeshoptimizer-dev
  libgl-dev libgl1-mesa-dri xvfb xauth python3 python3-matplotlib
  libcurl4-openssl-dev nginx
  emscripten chromium
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
