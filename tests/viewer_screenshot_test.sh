#!/bin/sh
# The real viewer in a real window (Xvfb + Mesa llvmpipe, OpenGL 3.3 core): screenshots of one
# frame after the base packet, after two refinement chunks and after all of them (arriving at
# a limited bandwidth, so the incremental upload path runs), against a full-quality render (the
# whole stream at once). Checks: no image is blank; every refinement brings the picture closer
# to the full-quality render; the incremental result equals the one-shot one. Also the error
# paths of the program: exit codes and messages for no display, a bad file, bad usage.
#
# With a mocast-server it also streams the file over loopback: the network path must give the
# same picture as the file path, and an unknown name must be a clear error.
#
# usage: viewer_screenshot_test.sh <mocast-view> <mocast> <work dir> [<mocast-server>]
# Exit 77 (skipped in ctest) when xvfb-run or python3 is missing.
set -eu
VIEW=$(readlink -f "$1")
MOCAST=$(readlink -f "$2")
OUT=$3
SERVER=${4:-}
[ -n "$SERVER" ] && SERVER=$(readlink -f "$SERVER")
PY=/usr/bin/python3
command -v xvfb-run >/dev/null 2>&1 || { echo "no xvfb-run: skipped"; exit 77; }
[ -x "$PY" ] || { echo "no $PY: skipped"; exit 77; }
mkdir -p "$OUT"
cd "$OUT"

fail() { echo "FAIL: $*"; exit 1; }

# Error paths first (no window needed).
set +e
env -u DISPLAY "$VIEW" /nonexistent.mocast >out.txt 2>err.txt; rc=$?
[ $rc -eq 2 ] && grep -q "no such file /nonexistent.mocast" err.txt || fail "missing file: rc $rc, $(cat err.txt)"
printf 'not a mocast file at all' >bad.mocast
"$VIEW" bad.mocast >out.txt 2>err.txt; rc=$?
[ $rc -eq 2 ] && grep -q "not a playable .mocast file" err.txt || fail "bad file: rc $rc, $(cat err.txt)"
"$VIEW" >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "no arguments: rc $rc"
"$VIEW" 127.0.0.1:1 walker >out.txt 2>err.txt; rc=$?
[ $rc -eq 2 ] && grep -q "cannot reach the server 127.0.0.1:1" err.txt || fail "unreachable: rc $rc, $(cat err.txt)"
set -e

# Small chunks: several refinement steps.
"$MOCAST" encode sample: -o sample.mocast -f --chunk 15% >/dev/null

set +e
env -u DISPLAY "$VIEW" sample.mocast --frames 1 >out.txt 2>err.txt; rc=$?
set -e
[ $rc -eq 2 ] && grep -q "cannot open a window" err.txt || fail "no display: rc $rc, $(cat err.txt)"

shot() {
  # xvfb-run -a picks a free display number, so parallel tests do not collide.
  xvfb-run -a -s "-screen 0 1280x720x24" "$VIEW" sample.mocast --no-panel --size 480x360 --frame 40 "$@"
}
shot --screenshot full.ppm
shot --screenshot base.ppm --after-chunks 0
shot --screenshot mid.ppm --after-chunks 2 --bandwidth 1M
shot --screenshot all.ppm --bandwidth 1M
shot --screenshot segments.ppm --color segment --after-chunks 0

IMAGES="full base mid all segments"
if [ -n "$SERVER" ]; then
  "$SERVER" --port 0 --quiet sample.mocast >server.out 2>server.err &
  SERVER_PID=$!
  trap 'kill $SERVER_PID 2>/dev/null || true' EXIT
  PORT=
  for _ in $(seq 1 100); do
    PORT=$(sed -n 's/^listening on .*:\([0-9][0-9]*\)$/\1/p' server.out)
    [ -n "$PORT" ] && break
    sleep 0.1
  done
  [ -n "$PORT" ] || fail "mocast-server did not start: $(cat server.err)"
  set +e
  "$VIEW" 127.0.0.1:$PORT nosuch >out.txt 2>err.txt; rc=$?
  set -e
  [ $rc -eq 2 ] && grep -q "unknown sequence 'nosuch'.*sample" err.txt || fail "unknown name: rc $rc, $(cat err.txt)"
  xvfb-run -a -s "-screen 0 1280x720x24" "$VIEW" 127.0.0.1:$PORT sample --no-panel --size 480x360 --frame 40 \
    --bandwidth 2M --screenshot net.ppm
  kill $SERVER_PID
  wait $SERVER_PID 2>/dev/null || true
  trap - EXIT
  IMAGES="$IMAGES net"
fi
export IMAGES

"$PY" - <<'PYEOF'
import sys

def load(path):
    with open(path, 'rb') as f:
        data = f.read()
    parts = data.split(b'\n', 3)
    assert parts[0] == b'P6', path
    w, h = map(int, parts[1].split())
    assert parts[2] == b'255'
    px = parts[3]
    assert len(px) == w * h * 3, path
    return w, h, px

def covered(img):
    # Pixels that differ from the background (the corner pixel): the mesh.
    w, h, px = img
    bg = px[0:3]
    return sum(1 for i in range(0, len(px), 3) if px[i:i + 3] != bg) / (w * h)

def diff(a, b):
    assert a[:2] == b[:2]
    pa, pb = a[2], b[2]
    return sum(abs(x - y) for x, y in zip(pa, pb)) / len(pa)

import os
imgs = {n: load(n + '.ppm') for n in os.environ['IMAGES'].split()}
ok = True
for n, img in imgs.items():
    c = covered(img)
    print(f'{n}: {c * 100:.1f}% of the pixels show the mesh')
    if c < 0.01:
        print(f'FAIL: {n} is blank'); ok = False
d_base, d_mid, d_all = (diff(imgs[n], imgs['full']) for n in ('base', 'mid', 'all'))
print(f'mean abs difference to the full-quality render: base {d_base:.4f}, after 2 chunks {d_mid:.4f}, all {d_all:.4f}')
if not d_base > 0.02:
    print('FAIL: the base-packet image should differ visibly from the full-quality one'); ok = False
if not d_mid < d_base:
    print('FAIL: two refinement chunks should bring the image closer to full quality'); ok = False
if not d_all < d_mid:
    print('FAIL: all chunks should be closer than two'); ok = False
if not d_all <= 0.1 * d_base:
    print('FAIL: the incremental all-chunks image should match the one-shot render'); ok = False
if 'net' in imgs:
    d_net = diff(imgs['net'], imgs['full'])
    print(f'network stream vs the file: {d_net:.4f}')
    if not d_net <= 0.1 * d_base:
        print('FAIL: the network stream should give the full-quality picture'); ok = False
if not diff(imgs['segments'], imgs['base']) > 1.0:
    print('FAIL: colouring by segment should change the picture'); ok = False
sys.exit(0 if ok else 1)
PYEOF
echo "viewer screenshots: ok"
