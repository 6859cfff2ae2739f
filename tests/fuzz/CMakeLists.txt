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
function(mocast_fuzzer name source)
  add_executable(${name} ${source} ${ARGN})
  target_link_libraries(${name} PRIVATE mocast_codec mocast_common)
  target_compile_options(${name} PRIVATE ${MOCAST_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${MOCAST_FUZZ_FLAGS})
endfunction()
mocast_fuzzer(fuzz_decoder fuzz_decoder.cpp)
mocast_fuzzer(fuzz_connectivity fuzz_connectivity.cpp)

# One reader target per format, from one source (fuzz_reader.cpp).
set(MOCAST_READER_FORMATS obj md2 md3 gltf pc2)
foreach(format IN LISTS MOCAST_READER_FORMATS)
  list(FIND MOCAST_READER_FORMATS ${format} number)
  math(EXPR number "${number} + 1")
  mocast_fuzzer(fuzz_${format} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${format} PRIVATE MOCAST_FUZZ_FORMAT=${number})
endforeach()

# The protocol's parsers: the client's ServerReader (compiled in, without the rest of the client
# library and its network dependencies) and the server's ClientMessage parse.
if(TARGET mocast_proto)
  mocast_fuzzer(fuzz_protocol fuzz_protocol.cpp ${PROJECT_SOURCE_DIR}/client/protocol.cpp)
  target_link_libraries(fuzz_protocol PRIVATE mocast_proto)
endif()

# The seed-corpus generator is an ordinary program (no libFuzzer main).
add_executable(gen_fuzz_corpus gen_fuzz_corpus.cpp)
target_link_libraries(gen_fuzz_corpus PRIVATE mocast_codec mocast_common)
if(TARGET mocast_proto)
  target_link_libraries(gen_fuzz_corpus PRIVATE mocast_proto)
  target_compile_definitions(gen_fuzz_corpus PRIVATE MOCAST_HAVE_PROTO)
endif()
