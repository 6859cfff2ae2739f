# One Catch2 executable per tests/test_*.cpp, sharing one precompiled main; every TEST_CASE is
# registered with ctest. Tests that need the shared real data get the "data" label and the
# fixture that unpacks the OBJ archives into the build tree (never into the repository).
find_package(Catch2 REQUIRED)
include(Catch)

add_library(mocast_catch_main OBJECT catch_main.cpp)
target_link_libraries(mocast_catch_main PUBLIC Catch2::Catch2)

set(MOCAST_TEST_DATA_DIR "${CMAKE_BINARY_DIR}/test-data")
add_test(NAME unpack_shared_data
  COMMAND ${CMAKE_COMMAND} -DDATA_DIR=${MOCAST_DATA_DIR} -DOUT_DIR=${MOCAST_TEST_DATA_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/unpack_data.cmake)
set_tests_properties(unpack_shared_data PROPERTIES FIXTURES_SETUP shared_data)

file(GLOB MOCAST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${MOCAST_TEST_SOURCES})
  get_filename_component(test_name ${source} NAME_WE)
  add_executable(${test_name} ${source} $<TARGET_OBJECTS:mocast_catch_main>)
  target_link_libraries(${test_name} PRIVATE mocast_codec mocast_common Catch2::Catch2)
  target_compile_definitions(${test_name} PRIVATE
    MOCAST_DATA_DIR="${MOCAST_DATA_DIR}"
    MOCAST_TEST_DATA_DIR="${MOCAST_TEST_DATA_DIR}"
    MOCAST_BINARY_DIR="${CMAKE_BINARY_DIR}"
    MOCAST_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
    MOCAST_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
  catch_discover_tests(${test_name}
    PROPERTIES FIXTURES_REQUIRED shared_data TIMEOUT 300)
endforeach()

# The loopback streaming tests also need the server and client libraries (test_streaming.cpp
# compiles to an empty test when proto/ is not built).
if(TARGET test_streaming AND TARGET mocast_server_lib AND TARGET mocast_client_lib)
  target_link_libraries(test_streaming PRIVATE mocast_server_lib mocast_client_lib)
endif()

# The hostile-input tests also run the `mocast` program (exit codes, out of memory, a full disk).
if(TARGET test_hostile AND TARGET mocast)
  add_dependencies(test_hostile mocast)
endif()

# The decoder-only library on its own (tests/decoder_only_test.cpp): linked with nothing from
# the encoder side, so it fails to link if decoding ever needs it.
add_executable(test_decoder_only decoder_only_test.cpp $<TARGET_OBJECTS:mocast_catch_main>)
target_link_libraries(test_decoder_only PRIVATE mocast_decoder mocast_common Catch2::Catch2)
target_compile_definitions(test_decoder_only PRIVATE
  MOCAST_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden" MOCAST_BINARY_DIR="${CMAKE_BINARY_DIR}")
catch_discover_tests(test_decoder_only PROPERTIES TIMEOUT 120)

# Streaming over HTTP from a real nginx (scripts/nginx_serve.sh), compared with the TCP
# protocol: also needs the server and client libraries, and mocast-fetch run as a program.
if(TARGET test_http AND TARGET mocast_server_lib AND TARGET mocast_client_lib)
  target_link_libraries(test_http PRIVATE mocast_server_lib mocast_client_lib)
  add_dependencies(test_http mocast-fetch)
endif()

# A short stream over a real tbf-shaped link between two network namespaces (needs root and
# netns; skipped with the reason otherwise). Alone, so its throughput is not measured against
# other tests' CPU load.
if(TARGET mocast-server AND TARGET mocast-fetch AND TARGET mocast-load-bench)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME shaped_link_tbf
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/shaped_link_test.py --build ${CMAKE_BINARY_DIR})
  set_tests_properties(shaped_link_tbf PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE
    FIXTURES_REQUIRED shared_data)
endif()

# The exporters' CLI round trip runs the mocast program.
if(TARGET test_export)
  add_dependencies(test_export mocast)
endif()
