# mocast_client_lib: the protocol (client/protocol.h) and its drivers, the transports (mocast
# protocol over TCP, HTTP byte ranges), the reconnect-and-resume loop and the progressive fetch
# (no GL; the viewer builds on it).
find_package(CURL REQUIRED)
add_library(mocast_client_lib STATIC protocol.cpp stream_client.cpp async_session.cpp chunk_stream.cpp
  http_stream.cpp resuming_stream.cpp fetch.cpp)
target_link_libraries(mocast_client_lib PUBLIC mocast_proto mocast_codec mocast_common Boost::headers Threads::Threads
  PRIVATE CURL::libcurl)

add_executable(mocast-fetch fetch_main.cpp)
target_link_libraries(mocast-fetch PRIVATE mocast_client_lib CLI11::CLI11)

# The GLFW viewer (client/viewer/, a separate task) builds on mocast_client_lib.
if(MOCAST_BUILD_VIEWER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/CMakeLists.txt)
  add_subdirectory(viewer)
endif()

# The load generator of the HTTP comparison (scripts/http_load.py drives it).
add_executable(mocast-stream-load stream_load.cpp)
target_link_libraries(mocast-stream-load PRIVATE mocast_client_lib CLI11::CLI11)
