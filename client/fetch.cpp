#include "client/fetch.h"

#include <algorithm>
#include <thread>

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
  StreamClient client;
  const std::string where = options.host + ":" + std::to_string(options.port);
  DecoderOptions decoder_options;
  decoder_options.skip = FrameSkip{std::max(1u, options.settings.k1), std::max(1u, options.settings.k2)};
  decoder_options.threads = options.decoder_threads;
  Clock::time_point start{};
  bool started = false;
  uint32_t connection = 0;
  Status last_error;

  for (int attempt = 0; attempt <= options.max_reconnects; ++attempt) {
    if (attempt > 0) {
      // Back off a little more each time: a restarting server needs a moment.
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(2000, 100 << std::min(attempt - 1, 5))));
    }
    Status connected = client.connect(options.host, options.port, options.connect_timeout);
    if (!connected.ok()) {
      if (connected.code() != ErrorCode::kIo) return connected;
      last_error = connected;
      continue;
    }
    if (started) ++result.reconnects;
    connection = result.reconnects;

    // What we already hold decides where this connection starts.
    const uint32_t resume = result.decoder.is_open() ? result.decoder.chunks_received() : 0;
    if (result.decoder.is_open() && result.decoder.chunks_received() == result.decoder.chunk_count()) {
      result.reason = wire::EndOfStream::COMPLETE;
      break;
    }
    StreamSettings settings = options.settings;
    if (settings.byte_budget > 0) {
      if (result.bytes >= settings.byte_budget) {
        result.reason = wire::EndOfStream::BUDGET_REACHED;
        break;
      }
      settings.byte_budget -= result.bytes;  // the server counts this subscription only
    }
    if (!started) {
      start = Clock::now();
      started = true;
    }
    MOCAST_RETURN_IF_ERROR([&]() -> Status {
      Status s = client.subscribe(options.name, settings, resume);
      return s.code() == ErrorCode::kIo ? Status() : s;  // a send failure shows up below as a drop
    }());

    bool ended = false;
    while (client.connected()) {
      StatusOr<StreamEvent> next = client.next_event(200ms);
      if (!next.ok()) {
        if (next.status().code() != ErrorCode::kIo) return next.status();
        last_error = next.status();
        break;
      }
      StreamEvent& event = *next;
      if (event.kind == StreamEvent::Kind::kNone) {
        if (Clock::now() - client.last_receive_time() > options.stall_timeout) {
          last_error = make_error(ErrorCode::kIo, "no data from " + where + " for the stall timeout");
          client.close();
        }
        continue;
      }
      if (event.kind == StreamEvent::Kind::kError) {
        // UNKNOWN_SEQUENCE, INVALID_ARGUMENT, BAD_STATE: retrying would get the same answer.
        return make_error(ErrorCode::kInvalid, "server: " + event.error.message());
      }
      if (event.kind == StreamEvent::Kind::kEnd) {
        result.reason = event.end.reason();
        ended = true;
        break;
      }
      ChunkArrival arrival;
      arrival.index = event.chunk_index;
      arrival.arrival_ms = ms_since(start);
      arrival.kg_reported = event.kg_after;
      arrival.connection = connection;
      if (event.kind == StreamEvent::Kind::kBase) {
        if (result.decoder.is_open()) return make_error(ErrorCode::kInvalid, "a second base packet arrived");
        MOCAST_RETURN_IF_ERROR(
            result.decoder.open(event.payload.data(), event.payload.size(), decoder_options).with_context("base packet"));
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
    if (ended) break;
    if (attempt == options.max_reconnects) {
      return make_error(ErrorCode::kIo, "connection to " + where + " lost: " + last_error.message() + " (after " +
                                            std::to_string(result.reconnects) + " reconnects)");
    }
  }
  if (result.reason == wire::EndOfStream::REASON_UNSPECIFIED) {
    return make_error(ErrorCode::kIo, "cannot reach " + where + ": " + last_error.message());
  }
  client.close();
  result.total_ms = started ? ms_since(start) : 0;
  return result;
}

}  // namespace mocast::client
