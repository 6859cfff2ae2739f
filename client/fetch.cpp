#include "client/fetch.h"

#include <algorithm>

#include "client/http_stream.h"
#include "client/resuming_stream.h"
#include "common/limits.h"

namespace mocast::client {

using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

StatusOr<FetchResult> fetch(const FetchOptions& options) {
  FetchResult result;
  Animation shown;  // the reconstruction after each payload, as a viewer would draw it
  std::unique_ptr<ChunkStream> transport;
  if (!options.url.empty()) {
    transport = std::make_unique<HttpChunkStream>(options.url, options.connect_timeout, options.stall_timeout);
  } else {
    transport = std::make_unique<TcpChunkStream>(options.host, options.port, options.name, options.connect_timeout);
  }
  ResumeOptions resume;
  resume.max_reconnects = options.max_reconnects;
  resume.stall_timeout = options.stall_timeout;
  ResumingStream stream(std::move(transport), resume);
  DecoderOptions decoder_options;
  decoder_options.skip = FrameSkip{std::max(1u, options.settings.k1), std::max(1u, options.settings.k2)};
  decoder_options.threads = options.decoder_threads;

  const Clock::time_point start = Clock::now();
  MOCAST_RETURN_IF_ERROR(stream.start(options.settings));
  while (true) {
    MOCAST_ASSIGN_OR_RETURN(StreamEvent event, stream.next_event(std::chrono::milliseconds(200)));
    if (event.kind == StreamEvent::Kind::kNone) continue;
    if (event.kind == StreamEvent::Kind::kError) {
      // UNKNOWN_SEQUENCE, INVALID_ARGUMENT, BAD_STATE: retrying would get the same answer.
      return make_error(ErrorCode::kInvalid, "server: " + event.error.message());
    }
    if (event.kind == StreamEvent::Kind::kEnd) {
      result.reason = event.end.reason();
      break;
    }
    ChunkArrival arrival;
    arrival.index = event.chunk_index;
    arrival.arrival_ms = ms_since(start);
    arrival.kg_reported = event.kg_after;
    arrival.connection = stream.connection();
    if (event.kind == StreamEvent::Kind::kBase) {
      if (result.decoder.is_open()) return make_error(ErrorCode::kInvalid, "a second base packet arrived");
      MOCAST_RETURN_IF_ERROR(
          result.decoder.open(event.payload.data(), event.payload.size(), decoder_options).with_context("base packet"));
      // The limits of every reader (common/limits.h), before reconstruct() allocates positions.
      MOCAST_RETURN_IF_ERROR(check_animation_size(result.decoder.header().num_vertices,
                                                  result.decoder.header().num_frames, InputLimits{}, "base packet"));
      arrival.significant_fraction = result.decoder.rd_table()[0].significant_fraction;
    } else {
      if (!result.decoder.is_open() || event.chunk_index != result.decoder.chunks_received()) {
        return make_error(ErrorCode::kInvalid, "chunk " + std::to_string(event.chunk_index) + " arrived out of order");
      }
      MOCAST_RETURN_IF_ERROR(result.decoder.add_chunk(event.payload.data(), event.payload.size())
                                 .with_context("chunk " + std::to_string(event.chunk_index)));
      arrival.significant_fraction = event.significant_fraction;
    }
    // A viewer redraws from the new reconstruction: time it the same way, so the figure is
    // "on screen" (the first reconstruct() also waits for the GFT bases).
    result.decoder.reconstruct(shown);
    result.bytes += event.payload.size();
    arrival.bytes = result.bytes;
    arrival.decoded_ms = ms_since(start);
    result.arrivals.push_back(arrival);
    if (options.on_payload) options.on_payload(arrival, result.decoder);
  }
  result.reconnects = stream.reconnects();
  result.transport = stream.stream().stats();
  stream.close();
  result.total_ms = ms_since(start);
  return result;
}

}  // namespace mocast::client
