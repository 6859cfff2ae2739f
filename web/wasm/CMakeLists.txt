# The progressive decoder as WebAssembly: a separate CMake project configured with emcmake by
# web/CMakeLists.txt (or by hand: emcmake cmake -S web/wasm -B build-wasm -DMOCAST_ROOT=. ...).
# It compiles the decoder-only sources (codec/CMakeLists.txt MOCAST_DECODER_SOURCES), the few
# common/ sources they need, zstd's C sources (from the npm package zstd-napi, fetched into the
# build tree by web/fetch_npm.sh) and the C API (mocast_wasm.cpp) into mocast_decoder.js + .wasm.
cmake_minimum_required(VERSION 3.25)
project(mocast_wasm LANGUAGES C CXX)

set(MOCAST_ROOT "" CACHE PATH "The mocast source tree")
set(MOCAST_DECODER_SOURCES "" CACHE STRING "Decoder sources (absolute paths)")
set(MOCAST_ZSTD_LIB "" CACHE PATH "zstd's lib/ folder")
set(MOCAST_WEB_OUT "" CACHE PATH "Where mocast_decoder.js and .wasm go")
foreach(v MOCAST_ROOT MOCAST_DECODER_SOURCES MOCAST_ZSTD_LIB MOCAST_WEB_OUT)
  if(NOT ${v})
    message(FATAL_ERROR "${v} is not set")
  endif()
endforeach()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# As the native build: no -ffast-math, the GFT bases must come out bit for bit. And the same
# operation order: the native build's Eigen runs its SSE2 kernels (x86-64's baseline), whose
# packet reductions sum in another order than its scalar path, so a scalar wasm build rebuilds
# slightly different bases and refinement stops helping (KG 0.47 % instead of 0.05 % on the
# sample). With -msse2 emscripten maps SSE2 onto WebAssembly SIMD and Eigen takes the same path.
add_compile_options(-Wall -Wno-unused-parameter -msimd128 -msse2)
include_directories(BEFORE SYSTEM ${CMAKE_CURRENT_SOURCE_DIR}/compat)
# clang announces itself as GCC 4.2, for which Eigen's SSE pmin/pmax use x86 inline assembly
# (a workaround for GCC < 6.3); as a newer GCC it takes the intrinsics emscripten provides. The
# only assembly left is an empty register-allocation barrier in Eigen's product kernel
# (asm("" : "+x,m"(x))), meaningless on WebAssembly: __asm__ is defined away.
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fgnuc-version=12.2.0> "$<$<COMPILE_LANGUAGE:CXX>:-D__asm__(...)=>")

file(GLOB ZSTD_SOURCES ${MOCAST_ZSTD_LIB}/common/*.c ${MOCAST_ZSTD_LIB}/compress/*.c
     ${MOCAST_ZSTD_LIB}/decompress/*.c)
add_library(wasm_zstd STATIC ${ZSTD_SOURCES})
target_include_directories(wasm_zstd PUBLIC ${MOCAST_ZSTD_LIB})
target_compile_definitions(wasm_zstd PRIVATE ZSTD_DISABLE_ASM=1 ZSTD_MULTITHREAD=0 XXH_NAMESPACE=ZSTD_)
target_compile_options(wasm_zstd PRIVATE -w)

# Debian's Eigen is headers only and works under emcc; the toolchain file hides the host's
# package configs, so the folder is named directly.
set(MOCAST_EIGEN_INCLUDE /usr/include/eigen3 CACHE PATH "Eigen headers")
if(NOT EXISTS ${MOCAST_EIGEN_INCLUDE}/Eigen/Dense)
  message(FATAL_ERROR "Eigen not found in ${MOCAST_EIGEN_INCLUDE} (scripts/setup.sh installs libeigen3-dev)")
endif()

set(COMMON_SOURCES animation bytes fresh_memory metrics status thread_pool zstd)
list(TRANSFORM COMMON_SOURCES PREPEND ${MOCAST_ROOT}/common/)
list(TRANSFORM COMMON_SOURCES APPEND .cpp)

add_executable(mocast_decoder ${CMAKE_CURRENT_SOURCE_DIR}/mocast_wasm.cpp ${MOCAST_DECODER_SOURCES} ${COMMON_SOURCES})
target_include_directories(mocast_decoder PRIVATE ${MOCAST_ROOT})
target_include_directories(mocast_decoder SYSTEM PRIVATE ${MOCAST_EIGEN_INCLUDE})
target_link_libraries(mocast_decoder PRIVATE wasm_zstd)
# ENVIRONMENT=web: emscripten 3.1.6's glue would take Node >= 18's fetch for a browser's.
# Memory grows (a long sequence decodes to hundreds of MB); a module factory, not a global.
target_link_options(mocast_decoder PRIVATE
  -sENVIRONMENT=web -sMODULARIZE=1 -sEXPORT_NAME=createMocastDecoder -sALLOW_MEMORY_GROWTH=1
  -sINITIAL_MEMORY=33554432 -sMAXIMUM_MEMORY=2147483648 -sFILESYSTEM=0 -sEXIT_RUNTIME=0
  "-sEXPORTED_FUNCTIONS=_malloc,_free"
  "-sEXPORTED_RUNTIME_METHODS=UTF8ToString")
set_target_properties(mocast_decoder PROPERTIES SUFFIX ".js" RUNTIME_OUTPUT_DIRECTORY ${MOCAST_WEB_OUT})
