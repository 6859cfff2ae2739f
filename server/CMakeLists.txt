# mocast_server_lib: catalog, sessions, throttling (linked by mocast-server and the tests).
add_library(mocast_server_lib STATIC catalog.cpp session.cpp server.cpp http_files.cpp)
target_link_libraries(mocast_server_lib PUBLIC mocast_proto mocast_codec mocast_common Boost::headers
  Threads::Threads)

add_executable(mocast-server main.cpp)
target_link_libraries(mocast-server PRIVATE mocast_server_lib CLI11::CLI11)

# The load benchmark (a program that prints figures; scripts/load_bench.py drives it).
add_executable(mocast-load-bench load_bench.cpp)
target_link_libraries(mocast-load-bench PRIVATE mocast_client_lib CLI11::CLI11)
