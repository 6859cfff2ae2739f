#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz) and runs each for a bounded time under ASan + UBSan.
#
#   scripts/fuzz.sh [SECONDS] [TARGETS...]   # per target, default 60; default: every target
#
# Targets: decoder (the .mocast decoder, structure-aware mutation that keeps CRCs right),
# connectivity, obj, md2, md3, gltf, pc2 (the readers), protocol (the client's ServerReader and
# the server's ClientMessage parse).
#
# Environment: MOCAST_FUZZ_BUILD_DIR (default build-fuzz), JOBS (build parallelism, default 2),
# NICE (niceness of the runs, default 10), PARALLEL (targets run at the same time, default 1),
# FUZZ_KEEP_CORPUS=1 (keep growing <build>/fuzz-corpus
# instead of starting from the fresh seeds).
#
# The fuzzers need clang: the whole tree is configured with CMAKE_CXX_COMPILER=clang++ in its
# own build directory, with MOCAST_SANITIZE=ON (ASan + UBSan everywhere) and
# -fsanitize=fuzzer-no-link on every target so that libFuzzer sees coverage of the codec, not only
# of the harness; -fno-sanitize-recover=all turns any UBSan report into a crash. Eigen's own
# functions carry no coverage instrumentation (tests/fuzz/coverage-ignorelist.txt: half the
# decoder target's time went to tracing the eigensolves' comparisons) but keep ASan and UBSan. The seed corpus
# is generated at run time by gen_fuzz_corpus from the current encoder (never committed), so
# .mocast seeds always have the current format version. Crashes and logs go to
# <build>/fuzz-artifacts; a crash found and fixed becomes a file in tests/fuzz/regressions/<target>/,
# which test_fuzz_regressions replays in the ordinary test suite.
#
# Prints per target: runs, runs per second (wall and CPU), coverage (libFuzzer's cov: edges and ft: features),
# corpus size and peak RSS; the same table at the end.
# Exit status: 0 when no fuzzer crashed, 1 when one did (its reproducer is printed), 2 on a
# build failure.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(decoder connectivity obj md2 md3 gltf pc2 protocol)
build_dir=${MOCAST_FUZZ_BUILD_DIR:-build-fuzz}
jobs=${JOBS:-2}
niceness=${NICE:-10}
parallel=${PARALLEL:-1}

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }

mkdir -p "$build_dir"
# The ignorelist is used under a name holding its hash: ccache does not hash the file a flag
# names, so an edited ignorelist under the same name would give objects instrumented by the
# old one (a -D with the hash is not enough either: ccache's preprocessor mode drops -D).
ignorelist=$(realpath "$build_dir")/coverage-ignorelist-$(sha256sum tests/fuzz/coverage-ignorelist.txt | cut -c1-16).txt
cp tests/fuzz/coverage-ignorelist.txt "$ignorelist"
cmake -S . -B "$build_dir" \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link -fno-sanitize-recover=all -fsanitize-coverage-ignorelist=$ignorelist" \
  -DMOCAST_SANITIZE=ON -DMOCAST_BUILD_FUZZERS=ON \
  -DMOCAST_BUILD_TESTS=OFF -DMOCAST_BUILD_BENCH=OFF -DMOCAST_BUILD_SERVER=ON -DMOCAST_BUILD_VIEWER=OFF \
  >"$build_dir/configure.log" 2>&1 || { cat "$build_dir/configure.log" >&2; exit 2; }
build_targets=(gen_fuzz_corpus)
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
nice -n "$niceness" cmake --build "$build_dir" -j"$jobs" --target "${build_targets[@]}" || exit 2

fuzz_bin=$build_dir/tests/fuzz
seeds=$build_dir/fuzz-seeds
# Fresh seeds are generated aside and replace only the seeds (and corpora) of the targets run
# here, so that another fuzz.sh on the same build directory keeps running undisturbed.
fresh=$(mktemp -d "$build_dir/fuzz-seeds.XXXXXX")
# The generator's own leaks are not what we look for; its encodes run under ASan too.
ASAN_OPTIONS=detect_leaks=0 "$fuzz_bin/gen_fuzz_corpus" "$fresh/decoder" "$fresh/connectivity" "$fresh" || { rm -rf "$fresh"; exit 2; }
mkdir -p "$seeds" "$build_dir/fuzz-artifacts"
for t in "${targets[@]}"; do
  rm -rf "${seeds:?}/$t"
  mkdir -p "$fresh/$t"
  mv "$fresh/$t" "$seeds/$t"
  [[ "${FUZZ_KEEP_CORPUS:-0}" == 1 ]] || rm -rf "$build_dir/fuzz-corpus/$t"
done
rm -rf "$fresh"

# One target: runs it, writes its summary line to <artifacts>/fuzz_<target>.summary, returns 1
# when the fuzzer stopped on a finding.
run_target() {
  local target=$1 log=$build_dir/fuzz-artifacts/fuzz_$1.log
  echo "== fuzz_$target for ${seconds}s (nice $niceness)"
  mkdir -p "$build_dir/fuzz-corpus/$target" "$seeds/$target"
  # rss/malloc limits: a hostile header must not make anything allocate gigabytes; a unit
  # taking more than 10 s is reported as a hang. max_len 4096: the seeds fit (the decoder's are
  # base packets of a few KB; longer inputs only add refinement bits and make runs slower).
  # Regression inputs of the target join the seeds.
  local extra=() options=() failed=0
  [[ -d tests/fuzz/regressions/$target ]] && extra+=(tests/fuzz/regressions/$target)
  # The decoder without entropic scheduling: twice the runs in the same time and no less
  # coverage (60 s each from the seeds: 27,552 runs, cov 2558 against 13,393, cov 2543).
  [[ $target == decoder ]] && options+=(-entropic=0)
  # The fuzzer's CPU seconds (user + system, from bash's time): on a shared machine its wall
  # time says little, so runs per CPU second are printed too.
  local TIMEFORMAT='%U %S' cpu_file=$build_dir/fuzz-artifacts/fuzz_$target.cpu
  if ! { time nice -n "$niceness" "$fuzz_bin/fuzz_$target" "${options[@]}" \
      -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 -max_len=4096 \
      -print_final_stats=1 -artifact_prefix="$build_dir/fuzz-artifacts/fuzz_$target-" \
      "$build_dir/fuzz-corpus/$target" "$seeds/$target" "${extra[@]}" >"$log" 2>&1; } 2>"$cpu_file"; then
    failed=1
    echo "fuzz_$target FAILED; log: $log" >&2
    grep -E "ERROR|SUMMARY|runtime error|fuzz_[a-z0-9]+:|Test unit written" "$log" | head -20 >&2 || true
  fi
  local runs rss last cov ft corpus cpu
  cpu=$(awk '{print $1 + $2}' "$cpu_file")
  runs=$(grep -oP '^stat::number_of_executed_units:\s*\K[0-9]+' "$log" || echo 0)
  rss=$(grep -oP '^stat::peak_rss_mb:\s*\K[0-9]+' "$log" || echo 0)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(grep -oP 'cov: \K[0-9]+' <<<"$last" || echo 0)
  ft=$(grep -oP 'ft: \K[0-9]+' <<<"$last" || echo 0)
  corpus=$(grep -oP 'corp: \K[0-9]+' <<<"$last" || echo 0)
  printf "%-13s %9s runs %8.0f runs/s  %6.1f CPU s %8.0f runs/CPU s  cov %6s  ft %6s  corpus %5s  peak RSS %5s MB  load %s\n" \
    "fuzz_$target" "$runs" "$(awk -v r="$runs" -v s="$seconds" 'BEGIN{print r/s}')" "$cpu" \
    "$(awk -v r="$runs" -v c="$cpu" 'BEGIN{print (c > 0 ? r / c : 0)}')" "$cov" "$ft" "$corpus" "$rss" \
    "$(cut -d' ' -f1-3 /proc/loadavg)" | tee "$build_dir/fuzz-artifacts/fuzz_$target.summary"
  return $failed
}

# PARALLEL targets at a time (each fuzzer is one process of one thread).
status=0
pids=()
for target in "${targets[@]}"; do
  run_target "$target" &
  pids+=($!)
  if [[ ${#pids[@]} -ge $parallel ]]; then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
echo "== summary (${seconds} s per target, $parallel at a time, nice $niceness, load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
for target in "${targets[@]}"; do cat "$build_dir/fuzz-artifacts/fuzz_$target.summary"; done
exit $status
