#!/usr/bin/env bash
# Runs the decoder's robustness tests under AddressSanitizer and UBSan.
#
#   scripts/asan_check.sh [--all]
#
# Configures its own build directory (MOCAST_ASAN_BUILD_DIR, default build-asan) with
# MOCAST_SANITIZE=ON (-fsanitize=address,undefined on every target, the compiler CMake picks),
# builds test_codec, test_connectivity and test_spiht, and runs
#   test_codec "[truncation],[reject]"   (every prefix length, malformed containers)
#   test_connectivity                    (garbage and truncated CONN streams, round trips)
#   test_spiht                           (every prefix of an embedded stream, ...)
# and with --all the whole of test_codec too. Real-data tests find the shared sequences
# unpacked into <build>/test-data (as ctest's fixture does). Exit status: non-zero when a test
# fails or any sanitizer report appears in the output (log: <build>/asan-check.log).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${MOCAST_ASAN_BUILD_DIR:-build-asan}
jobs=${JOBS:-2}
all=0
[[ "${1:-}" == "--all" ]] && all=1

mkdir -p "$build_dir"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOCAST_SANITIZE=ON \
  -DMOCAST_BUILD_TESTS=ON -DMOCAST_BUILD_BENCH=OFF -DMOCAST_BUILD_SERVER=OFF -DMOCAST_BUILD_VIEWER=OFF \
  >"$build_dir/configure.log" 2>&1 || { cat "$build_dir/configure.log" >&2; exit 2; }
cmake --build "$build_dir" -j"$jobs" --target test_codec test_connectivity test_spiht || exit 2
data_dir=$(sed -n 's/^MOCAST_DATA_DIR:PATH=//p' "$build_dir/CMakeCache.txt")
cmake -DDATA_DIR="$data_dir" -DOUT_DIR="$build_dir/test-data" -P tests/unpack_data.cmake

# halt_on_error: the first report ends the run with a non-zero status (UBSan otherwise
# continues after printing); the log is also searched, in case a report came from a thread that
# a test survived.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
log=$build_dir/asan-check.log
: >"$log"
status=0
run() {
  echo "== $*" | tee -a "$log"
  if ! "$@" >>"$log" 2>&1; then
    status=1
    echo "FAILED: $*" | tee -a "$log" >&2
  fi
  tail -n 2 "$log"
}
run "$build_dir/tests/test_codec" "[truncation],[reject]"
run "$build_dir/tests/test_connectivity"
run "$build_dir/tests/test_spiht"
if [[ $all == 1 ]]; then run "$build_dir/tests/test_codec"; fi

if grep -nE "ERROR: (AddressSanitizer|LeakSanitizer)|runtime error:" "$log" >&2; then
  echo "asan_check: sanitizer reports found (log: $log)" >&2
  status=1
fi
[[ $status == 0 ]] && echo "asan_check: no sanitizer reports, all tests passed (log: $log)"
exit $status
