# mocast_common: animation data, format readers and writers, measures, bit/byte I/O, status,
# the thread pool, the timer and the zstd wrapper.
file(GLOB MOCAST_COMMON_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/formats/*.cpp)
add_library(mocast_common STATIC ${MOCAST_COMMON_SOURCES})
target_link_libraries(mocast_common PUBLIC Threads::Threads PRIVATE PkgConfig::ZSTD)
