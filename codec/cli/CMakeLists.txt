# The `mocast` program: main.cpp plus one cmd_<name>.cpp per subcommand.
file(GLOB MOCAST_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mocast ${MOCAST_CLI_SOURCES})
target_compile_definitions(mocast PRIVATE MOCAST_VERSION="${PROJECT_VERSION}")
target_link_libraries(mocast PRIVATE mocast_codec mocast_common CLI11::CLI11 nlohmann_json::nlohmann_json)
