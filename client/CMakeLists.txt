# mocast_client_lib: protocol client and progressive fetch (no GL; the viewer builds on it).
add_library(mocast_client_lib STATIC protocol.cpp stream_client.cpp async_session.cpp fetch.cpp)
target_link_libraries(mocast_client_lib PUBLIC mocast_proto mocast_codec mocast_common Boost::headers Threads::Threads)

add_executable(mocast-fetch fetch_main.cpp)
target_link_libraries(mocast-fetch PRIVATE mocast_client_lib CLI11::CLI11)

# The GLFW viewer (client/viewer/, a separate task) builds on mocast_client_lib.
if(MOCAST_BUILD_VIEWER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/CMakeLists.txt)
  add_subdirectory(viewer)
endif()
