# libFuzzer targets (MOCAST_BUILD_FUZZERS; clang only). scripts/fuzz.sh configures a separate
# build tree with clang++, this option, MOCAST_SANITIZE and
# CMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link -fno-sanitize-recover=all", so that the codec
# libraries carry coverage instrumentation (without it libFuzzer only sees the harness) and any
# UBSan finding stops the run.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOCAST_BUILD_FUZZERS needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "CMAKE_CXX_FLAGS lacks -fsanitize=fuzzer-no-link: the codec is not "
                  "coverage-instrumented, so the fuzzers explore blindly (use scripts/fuzz.sh)")
endif()

set(MOCAST_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
foreach(fuzzer fuzz_decoder fuzz_connectivity)
  add_executable(${fuzzer} ${fuzzer}.cpp)
  target_link_libraries(${fuzzer} PRIVATE mocast_codec mocast_common)
  target_compile_options(${fuzzer} PRIVATE ${MOCAST_FUZZ_FLAGS})
  target_link_options(${fuzzer} PRIVATE ${MOCAST_FUZZ_FLAGS})
endforeach()

# The seed-corpus generator is an ordinary program (no libFuzzer main).
add_executable(gen_fuzz_corpus gen_fuzz_corpus.cpp)
target_link_libraries(gen_fuzz_corpus PRIVATE mocast_codec mocast_common)
