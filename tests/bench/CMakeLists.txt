# Benchmark programs: they print figures and are not part of the test run.
add_executable(bench_analysis bench_analysis.cpp)
target_link_libraries(bench_analysis PRIVATE mocast_codec mocast_common)
target_compile_definitions(bench_analysis PRIVATE
  MOCAST_DATA_DIR="${MOCAST_DATA_DIR}"
  MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")

# mocast against quantised positions + zstd and Draco per frame (issue 4, "Measured side by
# side"). Needs libdraco (Debian's libdraco-dev); skipped without it so the rest still builds.
find_package(draco QUIET)
if(draco_FOUND)
  add_executable(bench_codec bench_codec.cpp)
  target_link_libraries(bench_codec PRIVATE mocast_codec mocast_common draco::draco PkgConfig::ZSTD
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_codec PRIVATE MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")
else()
  message(STATUS "libdraco not found: bench_codec is not built")
endif()
