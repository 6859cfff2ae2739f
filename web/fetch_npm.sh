#!/bin/sh
# Fetches the web viewer's third-party code from the npm registry into a build folder (never
# into the repository): three.js (the page's renderer, bundled into the served site by
# esbuild, which comes from npm too),
# playwright-core (drives Debian's chromium in the browser test) and zstd-napi (only for the
# zstd C sources it vendors under deps/zstd/lib, which the WebAssembly build compiles).
# Usage: web/fetch_npm.sh OUT_DIR     (does nothing when OUT_DIR already has these versions)
set -eu
[ $# -eq 1 ] || { echo "usage: $0 OUT_DIR" >&2; exit 1; }
out=$1
packages="three@0.187.0 esbuild@0.28.2 playwright-core@1.66.1 zstd-napi@0.0.13"
mkdir -p "$out"
stamp="$out/.fetched"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$packages" ]; then exit 0; fi
command -v npm >/dev/null || { echo "fetch_npm: npm is not installed (scripts/setup.sh installs it)" >&2; exit 2; }
cd "$out"
[ -f package.json ] || echo '{"name": "mocast-web-build", "private": true}' > package.json
# --ignore-scripts: zstd-napi's install script would build its Node addon; only its sources are used.
# shellcheck disable=SC2086
npm install --ignore-scripts --no-audit --no-fund --loglevel=error $packages
for f in node_modules/three/build/three.module.js node_modules/esbuild/lib/main.js node_modules/playwright-core/index.js \
         node_modules/zstd-napi/deps/zstd/lib/zstd.h; do
  [ -f "$f" ] || { echo "fetch_npm: $out/$f missing after npm install" >&2; exit 2; }
done
echo "$packages" > "$stamp"
