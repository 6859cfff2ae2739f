#include "client/chunk_stream.h"

namespace mocast::client {

TcpChunkStream::TcpChunkStream(std::string host, uint16_t port, std::string name,
                               std::chrono::milliseconds connect_timeout)
    : host_(std::move(host)), port_(port), name_(std::move(name)), connect_timeout_(connect_timeout) {}

std::string TcpChunkStream::where() const { return host_ + ":" + std::to_string(port_); }

Status TcpChunkStream::start(const StreamSettings& settings, uint32_t from_chunk) {
  if (!client_.connected()) {
    MOCAST_RETURN_IF_ERROR(client_.connect(host_, port_, connect_timeout_));
    counted_ = 0;
  }
  ++stats_.requests;
  return client_.subscribe(name_, settings, from_chunk);
}

StatusOr<StreamEvent> TcpChunkStream::next_event(std::chrono::milliseconds timeout) {
  StatusOr<StreamEvent> event = client_.next_event(timeout);
  stats_.body_bytes += client_.payload_bytes() - counted_;
  counted_ = client_.payload_bytes();
  return event;
}

}  // namespace mocast::client
