#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz) and runs each for a bounded time.
#
#   scripts/fuzz.sh [SECONDS]     # per fuzzer, default 60
#
# Environment: MOCAST_FUZZ_BUILD_DIR (default build-fuzz), JOBS (build parallelism, default 2).
#
# The fuzzers need clang: the whole tree is configured with CMAKE_CXX_COMPILER=clang++ in its
# own build directory, with MOCAST_SANITIZE=ON (ASan + UBSan everywhere) and
# -fsanitize=fuzzer-no-link on every target so that libFuzzer sees coverage of the codec, not only
# of the harness; -fno-sanitize-recover=all turns any UBSan report into a crash. The seed corpus
# is generated at run time by gen_fuzz_corpus from the current encoder (never committed).
# Each run starts from the fresh seeds (the format is still changing, and inputs of an older
# encoder mostly stop at the CRC); FUZZ_KEEP_CORPUS=1 keeps growing <build>/fuzz-corpus instead.
# Crashes and logs go to <build>/fuzz-artifacts.
# Exit status: 0 when no fuzzer crashed, 1 when one did (its reproducer is printed), 2 on a
# build failure.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
build_dir=${MOCAST_FUZZ_BUILD_DIR:-build-fuzz}
jobs=${JOBS:-2}

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }

mkdir -p "$build_dir"
cmake -S . -B "$build_dir" \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link -fno-sanitize-recover=all" \
  -DMOCAST_SANITIZE=ON -DMOCAST_BUILD_FUZZERS=ON \
  -DMOCAST_BUILD_TESTS=OFF -DMOCAST_BUILD_BENCH=OFF -DMOCAST_BUILD_SERVER=OFF -DMOCAST_BUILD_VIEWER=OFF \
  >"$build_dir/configure.log" 2>&1 || { cat "$build_dir/configure.log" >&2; exit 2; }
cmake --build "$build_dir" -j"$jobs" --target fuzz_decoder fuzz_connectivity gen_fuzz_corpus || exit 2

fuzz_bin=$build_dir/tests/fuzz
seeds=$build_dir/fuzz-seeds
rm -rf "$seeds"
# The generator's own leaks are not what we look for; its encodes run under ASan too.
ASAN_OPTIONS=detect_leaks=0 "$fuzz_bin/gen_fuzz_corpus" "$seeds/decoder" "$seeds/connectivity" || exit 2
[[ "${FUZZ_KEEP_CORPUS:-0}" == 1 ]] || rm -rf "$build_dir/fuzz-corpus"
mkdir -p "$build_dir/fuzz-corpus/decoder" "$build_dir/fuzz-corpus/connectivity" "$build_dir/fuzz-artifacts"

status=0
for target in decoder connectivity; do
  echo "== fuzz_$target for ${seconds}s"
  log=$build_dir/fuzz-artifacts/fuzz_$target.log
  # rss/malloc limits: a hostile header must not make the decoder allocate gigabytes; a unit
  # taking more than 60 s is reported as a hang. max_len 8192: the seeds' base packets fit
  # (a few KB), longer inputs only add refinement bits and make each run slower (a full sample
  # decode takes ~0.3 s under the sanitizers).
  if ! "$fuzz_bin/fuzz_$target" \
      -max_total_time="$seconds" -timeout=60 -rss_limit_mb=2048 -malloc_limit_mb=2048 -max_len=8192 \
      -print_final_stats=1 -artifact_prefix="$build_dir/fuzz-artifacts/fuzz_$target-" \
      "$build_dir/fuzz-corpus/$target" "$seeds/$target" >"$log" 2>&1; then
    status=1
    echo "fuzz_$target FAILED; log: $log" >&2
    grep -E "ERROR|SUMMARY|runtime error|fuzz_(decoder|connectivity):|Test unit written" "$log" | head -20 >&2 || true
  fi
  grep -E "^stat::(number_of_executed_units|new_units_added|peak_rss_mb)|^#[0-9]+.*DONE" "$log" || true
done
exit $status
