# mocast_codec: analysis, GFT, SPIHT, container. A pure library: no network, no GL.
file(GLOB MOCAST_CODEC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mocast_codec STATIC ${MOCAST_CODEC_SOURCES})
target_link_libraries(mocast_codec PUBLIC mocast_common PRIVATE PkgConfig::ZSTD)

add_subdirectory(cli)
