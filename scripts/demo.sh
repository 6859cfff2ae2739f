#!/usr/bin/env bash
# The main job on the built-in default: set-up, build, generate the built-in sample animation,
# encode it, and show what a receiver gets from the base packet and from the whole stream.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
build_dir=${MOCAST_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" -j"$(nproc)" --target mocast
mocast="$build_dir/codec/cli/mocast"
out="$build_dir/demo"
rm -rf "$out"
mkdir -p "$out"

echo "== the built-in sample"
"$mocast" info sample:
echo "== encode"
"$mocast" encode sample: -o "$out/creature.mocast"
echo "== the stream: sections and rate-distortion table"
"$mocast" info "$out/creature.mocast"
echo "== a receiver with the base packet only"
"$mocast" decode "$out/creature.mocast" -o "$out/base.pc2" --chunks 0
"$mocast" eval sample: "$out/base.pc2"
echo "== a receiver with the whole stream"
"$mocast" decode "$out/creature.mocast" -o "$out/full.pc2"
"$mocast" eval sample: "$out/full.pc2"
echo "== frame skipping k1=2 k2=4 (gentle and steady segments)"
"$mocast" decode "$out/creature.mocast" -o "$out/skip.pc2" --k1 2 --k2 4
"$mocast" eval sample: "$out/skip.pc2"
echo "demo: outputs in $out"
