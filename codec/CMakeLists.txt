# mocast_decoder: everything a receiver needs and nothing else: the container and base-packet
# sections, the stream layout, the temporal transform, SPIHT, the GFT bases, the connectivity
# coder, the progressive decoder, the server's chunk filter and the stream policy every sender
# and receiver shares (stream_policy.h). No encoder, no analysis, no
# network, no GL: the WebAssembly build compiles exactly these sources (with mocast_common).
set(MOCAST_DECODER_SOURCES
  chunk_filter.cpp connectivity.cpp container.cpp decoder.cpp format_version.cpp gft.cpp
  mesh_graph.cpp spiht.cpp stream_description.cpp stream_header.cpp stream_layout.cpp
  stream_policy.cpp temporal.cpp vertex_order.cpp)
list(TRANSFORM MOCAST_DECODER_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
add_library(mocast_decoder STATIC ${MOCAST_DECODER_SOURCES})
target_link_libraries(mocast_decoder PUBLIC mocast_common Eigen3::Eigen Threads::Threads)
# For the WebAssembly build, which compiles these sources itself (web/wasm/CMakeLists.txt).
set(MOCAST_DECODER_SOURCES "${MOCAST_DECODER_SOURCES}" PARENT_SCOPE)

# mocast_codec: the decoder plus the encoder side (motion analysis, k-means, rate control) and
# the loading of any input a program takes (codec/input.h). A pure library: no network, no GL.
add_library(mocast_codec STATIC
  analysis.cpp encoder.cpp encoder_model.cpp frame_clustering.cpp input.cpp kmeans.cpp motion_classes.cpp
  motion_curves.cpp motion_features.cpp segmentation.cpp stream_writer.cpp trajectory_basis.cpp)
target_link_libraries(mocast_codec PUBLIC mocast_decoder mocast_common)

add_subdirectory(cli)
