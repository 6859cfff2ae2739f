#!/bin/sh
# Prints the web viewer's figures (README "Watching in a browser"): web/bench/web_bench.mjs.
# Usage: web/bench/run_web_bench.sh [--build build] [--runs 5] [--sequence pcow]
set -eu
cd "$(dirname "$0")/../.."
exec node web/bench/web_bench.mjs "$@"
