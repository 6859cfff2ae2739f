# mocast_proto: the generated protobuf code of mocast.proto plus the framing helpers.
# Generated into <build>/proto/ so that sources include "proto/mocast.pb.h".
add_library(mocast_proto STATIC framing.cpp mocast.proto)
protobuf_generate(TARGET mocast_proto
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours to keep warning-free; SYSTEM also quiets its header in our code.
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/mocast.pb.cc PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(mocast_proto SYSTEM PUBLIC ${PROJECT_BINARY_DIR})
target_link_libraries(mocast_proto PUBLIC protobuf::libprotobuf)
