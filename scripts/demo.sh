#!/usr/bin/env bash
# The main job on the built-in default: set-up, build, generate the built-in sample animation,
# encode it, serve it on loopback and stream it to a headless client at 4.49 Mbit/s, once in
# full and once stopping at a quality target with frame skipping, printing what happens.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
build_dir=${MOCAST_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" -j"$(nproc)" --target mocast mocast-server mocast-fetch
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

echo "== serve it on loopback"
"$build_dir/server/mocast-server" --port 0 "$out/creature.mocast" > "$out/server.log" 2> "$out/server.err" &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  grep -q "listening on" "$out/server.log" 2>/dev/null && break
  sleep 0.1
done
address=$(sed -n 's/^listening on \([^ ]*\).*/\1/p' "$out/server.log" | head -n 1)
[ -n "$address" ] || { echo "demo: the server did not start"; cat "$out/server.err"; exit 2; }
echo "server at $address"

echo "== stream the whole sequence at 4.49 Mbit/s"
"$build_dir/client/mocast-fetch" "$address" creature --bandwidth 4.49M --out "$out/streamed.pc2" \
  --log "$out/arrivals.csv" --original sample:
echo "== stream again with k1=2 k2=4 frame skipping, stopping at KG 1 % (the server counts the skipped frames in the KG it reports)"
"$build_dir/client/mocast-fetch" "$address" creature --bandwidth 4.49M --target-kg 1 --k1 2 --k2 4 \
  --out "$out/skipped.pc2" --original sample:

kill "$server"
wait "$server" 2>/dev/null || true
trap - EXIT
echo "== server log"
cat "$out/server.err"
echo "demo: outputs in $out (per-chunk arrival log: $out/arrivals.csv)"
