# Benchmark programs: they print figures and are not part of the test run.
add_executable(bench_analysis bench_analysis.cpp)
target_link_libraries(bench_analysis PRIVATE mocast_codec mocast_common)
target_compile_definitions(bench_analysis PRIVATE
  MOCAST_DATA_DIR="${MOCAST_DATA_DIR}"
  MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")
