cmake_minimum_required(VERSION 3.25)
project(mocast VERSION 0.1.0 LANGUAGES CXX)

# One build, parts switchable. Every dependency comes from Debian's packages
# (scripts/setup.sh installs them).
option(MOCAST_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MOCAST_BUILD_SERVER "Build the streaming server and headless client" ON)
option(MOCAST_BUILD_VIEWER "Build the GLFW viewer" ON)
option(MOCAST_BUILD_BENCH "Build the benchmark programs" ON)
option(MOCAST_BUILD_WEB "Build the WebAssembly decoder, the web viewer and its browser test (needs emscripten, node, npm)" ON)
option(MOCAST_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(MOCAST_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings on everywhere. No -ffast-math anywhere: the decoder must rebuild the GFT basis
# bit-identically to the encoder, which needs IEEE semantics (codec/FORMAT.md).
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(MOCAST_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# The source tree root is the include root: #include "common/animation.h".
include_directories(${PROJECT_SOURCE_DIR})

# Where tests and benchmarks find the shared real data (never copied into the repository).
set(MOCAST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of shared real sequences")
get_filename_component(MOCAST_DATA_DIR "${MOCAST_DATA_DIR}" ABSOLUTE)

add_subdirectory(common)
add_subdirectory(codec)
if(MOCAST_BUILD_SERVER OR MOCAST_BUILD_VIEWER)
  find_package(Protobuf REQUIRED)
  find_package(Boost 1.74 REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()
if(MOCAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MOCAST_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/tests/bench/CMakeLists.txt)
  add_subdirectory(tests/bench)
endif()
if(MOCAST_BUILD_WEB)
  add_subdirectory(web)
endif()
if(MOCAST_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
