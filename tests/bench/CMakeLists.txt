# Benchmark programs: they print figures and are not part of the test run.
add_executable(bench_analysis bench_analysis.cpp)
target_link_libraries(bench_analysis PRIVATE mocast_codec mocast_common)
target_compile_definitions(bench_analysis PRIVATE
  MOCAST_DATA_DIR="${MOCAST_DATA_DIR}"
  MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")

add_executable(bench_spiht bench_spiht.cpp)
target_link_libraries(bench_spiht PRIVATE mocast_codec mocast_common)

add_executable(bench_decode bench_decode.cpp)
target_link_libraries(bench_decode PRIVATE mocast_decoder mocast_common)

# mocast beside its anchors (issue 11): trajectory PCA, quantised positions + zstd, Draco, glTF
# morph targets through meshoptimizer. Needs libdraco-dev, liblzma-dev and libmeshoptimizer-dev
# (scripts/setup.sh installs them); skipped without them so the rest still builds.
find_package(draco QUIET)
find_package(meshoptimizer QUIET)
pkg_check_modules(LZMA QUIET IMPORTED_TARGET liblzma)
if(draco_FOUND AND LZMA_FOUND AND meshoptimizer_FOUND)
  add_executable(bench_codec bench_codec.cpp anchor_pca.cpp anchor_gltf.cpp)
  target_link_libraries(bench_codec PRIVATE mocast_codec mocast_common draco::draco PkgConfig::ZSTD
                        PkgConfig::LZMA meshoptimizer::meshoptimizer nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_codec PRIVATE MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")
  # Encode / decode speed beside Draco's (issue 16).
  add_executable(bench_speed bench_speed.cpp)
  target_link_libraries(bench_speed PRIVATE mocast_codec mocast_common draco::draco)
  target_compile_definitions(bench_speed PRIVATE MOCAST_TEST_DATA_DIR="${CMAKE_BINARY_DIR}/test-data")
else()
  message(STATUS "libdraco, liblzma or meshoptimizer not found: bench_codec and bench_speed are not built")
endif()
