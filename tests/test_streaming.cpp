// The streaming server and client on loopback: exact decodes, the stop rules, frame skipping,
// throttling, hostile and broken clients, and resuming after a dropped connection. Every test
// uses an ephemeral port and bounded waits; the sample is short so the whole file runs in
// seconds.
#if __has_include("proto/mocast.pb.h")  // built only with the server or the viewer (proto/)

#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <future>
#include <thread>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "client/async_session.h"
#include "client/fetch.h"
#include "client/protocol.h"
#include "client/stream_client.h"
#include "codec/chunk_filter.h"
#include "codec/decoder.h"
#include "codec/encoder.h"
#include "common/metrics.h"
#include "common/sample.h"
#include "proto/framing.h"
#include "server/catalog.h"
#include "server/server.h"
#include "tests/streaming_fixtures.h"

using namespace mocast;
using namespace std::chrono_literals;
namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using test::quiet_options;
using test::reconstruct;
using test::same_positions;

namespace {

const Animation& sample() { return test::stream_sample(); }
const std::vector<uint8_t>& sample_file() { return test::stream_sample_file(); }

const server::Catalog& catalog() {
  static const server::Catalog c = [] {
    server::Catalog cat;
    auto item = server::CatalogItem::make("sample", sample_file());
    REQUIRE(item.ok());
    cat.add(std::move(item).value());
    return cat;
  }();
  return c;
}

const server::CatalogItem& item() { return *catalog().find("sample"); }

Animation local_decode(const FrameSkip& skip = {}) {
  DecodeLimits limits;
  limits.options.skip = skip;
  auto decoded = decode_file(sample_file(), limits);
  REQUIRE(decoded.ok());
  return std::move(decoded).value();
}

client::FetchOptions fetch_options(uint16_t port) {
  client::FetchOptions o;
  o.port = port;
  o.name = "sample";
  o.max_reconnects = 3;
  o.stall_timeout = 5s;
  o.decoder_threads = 2;
  return o;
}

// Polls `pred` until it holds or the time is up.
template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds limit) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return pred();
}

bool any_reason_contains(const server::Server& s, const std::string& text) {
  for (const std::string& r : s.stats().close_reasons) {
    if (r.find(text) != std::string::npos) return true;
  }
  return false;
}

// A raw connection for speaking (or abusing) the protocol by hand, with receive timeouts.
struct RawClient {
  asio::io_context io;
  tcp::socket socket{io};

  // `source`: the loopback address to connect from (127.0.0.0/8 is all local).
  explicit RawClient(uint16_t port, int receive_buffer = 0, const char* source = nullptr) {
    socket.open(tcp::v4());
    if (receive_buffer > 0) socket.set_option(asio::socket_base::receive_buffer_size(receive_buffer));
    if (source) socket.bind({asio::ip::make_address(source), 0});
    socket.connect({asio::ip::make_address("127.0.0.1"), port});
    timeval tv{5, 0};  // no read in these tests may block for longer
    setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  void send_bytes(const std::string& bytes) { asio::write(socket, asio::buffer(bytes)); }
  void send(const wire::ClientMessage& m) { send_bytes(wire::encode_frame(m)); }
  void hello(uint32_t version = wire::kProtocolVersion) {
    wire::ClientMessage m;
    m.mutable_hello()->set_protocol_version(version);
    send(m);
  }
  // The next message, or nullopt on EOF / error / timeout.
  std::optional<wire::ServerMessage> receive() {
    uint8_t header[4];
    boost::system::error_code ec;
    asio::read(socket, asio::buffer(header), ec);
    if (ec) return std::nullopt;
    std::string body(wire::decode_frame_length(header), '\0');
    asio::read(socket, asio::buffer(body), ec);
    if (ec) return std::nullopt;
    wire::ServerMessage m;
    if (!m.ParseFromString(body)) return std::nullopt;
    return m;
  }
  // True when the server closed the connection (EOF) within the receive timeout.
  bool closed_by_peer() {
    uint8_t byte;
    boost::system::error_code ec;
    while (true) {
      socket.read_some(asio::buffer(&byte, 1), ec);
      if (ec) return ec == asio::error::eof || ec == asio::error::connection_reset;
    }
  }
};

// A TCP proxy that cuts its first connection after `drop_after` bytes towards the client;
// later connections pass through. Models a dropped link for the resume test.
class DroppingProxy {
 public:
  DroppingProxy(uint16_t upstream, uint64_t drop_after)
      : acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)), upstream_(upstream), drop_after_(drop_after) {
    accept();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~DroppingProxy() {
    io_.stop();
    thread_.join();
  }
  uint16_t port() const { return acceptor_.local_endpoint().port(); }
  int connections() const { return connections_; }

 private:
  struct Pair : std::enable_shared_from_this<Pair> {
    tcp::socket down, up;
    std::array<uint8_t, 16384> to_client{}, to_server{};
    uint64_t forwarded = 0, limit = UINT64_MAX;
    Pair(tcp::socket d, asio::io_context& io) : down(std::move(d)), up(io) {}
    void close() {
      boost::system::error_code ec;
      down.close(ec);
      up.close(ec);
    }
    void pump_down() {
      up.async_read_some(asio::buffer(to_client), [self = shared_from_this()](boost::system::error_code ec, size_t n) {
        if (ec) return self->close();
        const size_t pass = size_t(std::min<uint64_t>(n, self->limit - self->forwarded));
        asio::async_write(self->down, asio::buffer(self->to_client.data(), pass),
                          [self, pass](boost::system::error_code e, size_t) {
                            self->forwarded += pass;
                            if (e || self->forwarded >= self->limit) return self->close();
                            self->pump_down();
                          });
      });
    }
    void pump_up() {
      down.async_read_some(asio::buffer(to_server), [self = shared_from_this()](boost::system::error_code ec, size_t n) {
        if (ec) return self->close();
        asio::async_write(self->up, asio::buffer(self->to_server.data(), n), [self](boost::system::error_code e, size_t) {
          if (e) return self->close();
          self->pump_up();
        });
      });
    }
  };
  void accept() {
    acceptor_.async_accept([this](boost::system::error_code ec, tcp::socket s) {
      if (ec) return;
      auto pair = std::make_shared<Pair>(std::move(s), io_);
      pair->up.connect({asio::ip::make_address("127.0.0.1"), upstream_}, ec);
      if (!ec) {
        if (connections_++ == 0) pair->limit = drop_after_;
        pair->pump_down();
        pair->pump_up();
      }
      accept();
    });
  }
  asio::io_context io_;
  tcp::acceptor acceptor_;
  uint16_t upstream_;
  uint64_t drop_after_;
  std::atomic<int> connections_{0};
  std::thread thread_;
};

}  // namespace

// ------------------------------------------------------------------------- chunk filter

TEST_CASE("chunk filter: filtered chunks decode like a local decode with the same skip", "[streaming][filter]") {
  auto built = ChunkFilter::build(sample_file());
  REQUIRE(built.ok());
  const ChunkFilter& filter = *built;
  const FrameSkip skip{2, 4};
  auto base_size = ProgressiveDecoder::base_packet_size(sample_file().data(), sample_file().size());
  REQUIRE(base_size.ok());

  ProgressiveDecoder decoder;
  DecoderOptions options;
  options.skip = skip;
  options.threads = 2;
  REQUIRE(decoder.open(sample_file().data(), size_t(*base_size), options).ok());
  uint64_t filtered = 0, original = 0;
  for (uint32_t c = 1; c < filter.chunk_count(); ++c) {
    const std::vector<uint8_t> payload = filter.payload(sample_file(), c, skip);
    CHECK(payload.size() == filter.payload_size(c, skip));
    filtered += payload.size();
    original += filter.payload_size(c, {});
    INFO("chunk " << c);
    REQUIRE(decoder.add_chunk(payload.data(), payload.size()).ok());
  }
  CHECK(filtered < original);
  Animation streamed;
  decoder.reconstruct(streamed);
  CHECK(same_positions(streamed, local_decode(skip)));
}

TEST_CASE("chunk filter: without skipping the payload is the file's own chunk", "[streaming][filter]") {
  auto built = ChunkFilter::build(sample_file());
  REQUIRE(built.ok());
  auto index = read_container_index(sample_file().data(), sample_file().size());
  REQUIRE(index.ok());
  for (uint32_t c = 1; c < built->chunk_count(); ++c) {
    const SectionEntry& e = index->sections[index->chunk_sections[c]];
    const std::vector<uint8_t> payload = built->payload(sample_file(), c, {});
    REQUIRE(payload.size() == e.length);
    CHECK(std::memcmp(payload.data(), sample_file().data() + e.offset, payload.size()) == 0);
  }
}

// ------------------------------------------------------------------------- streams

TEST_CASE("a full stream decodes to exactly the local decode", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  auto r = client::fetch(fetch_options(srv.port()));
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  CHECK(r->bytes == item().index().file_bytes);
  CHECK(r->decoder.chunks_received() == item().chunk_count());
  REQUIRE(r->arrivals.size() == item().chunk_count());
  for (size_t i = 0; i < r->arrivals.size(); ++i) {
    CHECK(r->arrivals[i].index == i);
    CHECK(r->arrivals[i].kg_reported == item().rd_table()[i].kg_error);
  }
  CHECK(same_positions(reconstruct(*r), local_decode()));
}

TEST_CASE("the catalog lists the sequence with its rate-distortion table", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  client::StreamClient c;
  REQUIRE(c.connect("127.0.0.1", srv.port()).ok());
  auto entries = c.list_catalog();
  REQUIRE(entries.ok());
  REQUIRE(entries->size() == 1);
  const wire::CatalogEntry& e = (*entries)[0];
  CHECK(e.name() == "sample");
  CHECK(e.num_vertices() == sample().num_vertices);
  CHECK(e.num_frames() == sample().num_frames);
  CHECK(e.bytes() == sample_file().size());
  CHECK(e.chunk_count() == item().chunk_count());
  CHECK(size_t(e.rd_table_size()) == item().rd_table().size());
}

TEST_CASE("stop-at-quality stops after the first chunk that meets the target", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  const auto& rd = item().rd_table();
  REQUIRE(rd.size() >= 5);
  for (uint32_t want : {0u, 1u, 3u}) {
    // A target between chunk want-1 and chunk want: the stream must end right after `want`.
    client::FetchOptions o = fetch_options(srv.port());
    o.settings.target_kg = want == 0 ? rd[0].kg_error * 1.01 : (rd[want].kg_error + rd[want - 1].kg_error) / 2;
    auto r = client::fetch(o);
    REQUIRE(r.ok());
    INFO("target " << o.settings.target_kg << " expected last chunk " << want);
    CHECK(r->reason == wire::EndOfStream::QUALITY_REACHED);
    CHECK(r->decoder.chunks_received() == want + 1);
    CHECK(r->arrivals.back().kg_reported <= o.settings.target_kg);
  }
}

TEST_CASE("a byte budget is never exceeded", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  const auto& rd = item().rd_table();
  const uint64_t base = item().base_bytes();
  for (uint64_t budget : {base - 1, base, base + 1, rd[2].end_byte - 1, rd[2].end_byte, rd[4].end_byte + 100}) {
    client::FetchOptions o = fetch_options(srv.port());
    o.settings.byte_budget = budget;
    auto r = client::fetch(o);
    REQUIRE(r.ok());
    INFO("budget " << budget);
    CHECK(r->bytes <= budget);
    CHECK(r->reason == wire::EndOfStream::BUDGET_REACHED);
    // As much as fits: the next chunk would have gone over.
    const uint32_t got = r->decoder.is_open() ? r->decoder.chunks_received() : 0;
    if (got < rd.size()) CHECK(rd[got].end_byte > budget);
    if (budget < base) CHECK(!r->decoder.is_open());
  }
}

TEST_CASE("k1/k2 send fewer bytes and the client fills the skipped frames", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  client::FetchOptions o = fetch_options(srv.port());
  o.settings.k1 = 2;
  o.settings.k2 = 4;
  auto r = client::fetch(o);
  INFO((r.ok() ? "ok" : r.status().to_string()));
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  CHECK(r->bytes < item().index().file_bytes);
  const Animation streamed = reconstruct(*r);
  CHECK(same_positions(streamed, local_decode(FrameSkip{2, 4})));
  // Every frame is filled: none is left at the origin, and the error stays moderate.
  for (uint32_t f = 0; f < streamed.num_frames; ++f) {
    double energy = 0;
    for (uint32_t i = 0; i < streamed.num_vertices * 3; ++i) energy += std::abs(streamed.frame(f)[i]);
    INFO("frame " << f);
    CHECK(energy > 0);
  }
  CHECK(kg_error(sample(), streamed) < 10.0);
  // The server reports the KG this session has, frame skipping included, not the file's.
  auto table = frame_skip_kg_table(sample_file(), FrameSkip{2, 4});
  REQUIRE(table.ok());
  REQUIRE(r->arrivals.size() == table->size());
  for (const auto& arrival : r->arrivals) CHECK(arrival.kg_reported == (*table)[arrival.index]);
  CHECK(r->arrivals.back().kg_reported == Approx(kg_error(sample(), streamed)).epsilon(0.05));
  CHECK(r->arrivals.back().kg_reported > item().rd_table().back().kg_error);
}

TEST_CASE("k that round to the same spacings share the server's filtered chunks", "[streaming]") {
  // k1 = 3, k2 = 5 are served as spacings 2 and 4: the same bytes as k1 = 2, k2 = 4, and a
  // decoder opened with 3 / 5 accepts them.
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  client::FetchOptions o = fetch_options(srv.port());
  o.settings.k1 = 3;
  o.settings.k2 = 5;
  auto r = client::fetch(o);
  INFO((r.ok() ? "ok" : r.status().to_string()));
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  CHECK(same_positions(reconstruct(*r), local_decode(FrameSkip{2, 4})));
  for (uint32_t c = 1; c < item().chunk_count(); ++c) {
    CHECK(item().chunk_payload(c, FrameSkip{3, 5}) == item().chunk_payload(c, FrameSkip{2, 4}));
  }
  CHECK(item().kg_table(FrameSkip{3, 5}) == item().kg_table(FrameSkip{2, 4}));
}

TEST_CASE("a bandwidth cap holds within 25 percent over about two seconds", "[streaming][slow]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  // The cap that spreads the whole file over two seconds.
  const uint64_t cap = uint64_t(double(sample_file().size()) * 8 / 2.0);
  client::StreamClient c;
  REQUIRE(c.connect("127.0.0.1", srv.port()).ok());
  client::StreamSettings settings;
  settings.bandwidth_bps = cap;
  const auto start = Clock::now();
  REQUIRE(c.subscribe("sample", settings).ok());
  uint64_t bytes = 0;
  bool ended = false;
  while (!ended && Clock::now() - start < 10s) {
    auto e = c.next_event(500ms);
    REQUIRE(e.ok());
    if (e->kind == client::StreamEvent::Kind::kEnd) ended = true;
    bytes += e->payload.size();
  }
  REQUIRE(ended);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const double achieved = double(bytes) * 8 / seconds;
  INFO("cap " << cap << " bit/s, achieved " << achieved << " bit/s over " << seconds << " s");
  CHECK(achieved <= 1.25 * double(cap));
  CHECK(achieved >= 0.75 * double(cap));
}

TEST_CASE("stop, continue and new settings mid-stream", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  client::StreamClient c;
  REQUIRE(c.connect("127.0.0.1", srv.port()).ok());
  client::StreamSettings settings;
  settings.bandwidth_bps = 100'000;  // slow enough that Stop lands mid-stream
  REQUIRE(c.subscribe("sample", settings).ok());
  uint32_t chunks = 0;
  std::optional<wire::EndOfStream> end;
  const auto deadline = Clock::now() + 10s;
  while (!end && Clock::now() < deadline) {
    auto e = c.next_event(200ms);
    REQUIRE(e.ok());
    if (e->kind == client::StreamEvent::Kind::kBase || e->kind == client::StreamEvent::Kind::kChunk) {
      CHECK(e->chunk_index == chunks);
      if (chunks++ == 1) REQUIRE(c.stop().ok());
    }
    if (e->kind == client::StreamEvent::Kind::kEnd) end = e->end;
  }
  REQUIRE(end);
  CHECK(end->reason() == wire::EndOfStream::STOPPED_BY_CLIENT);
  CHECK(end->chunks_sent() == chunks);
  CHECK(end->next_chunk() == chunks);
  CHECK(chunks < item().chunk_count());

  // Lift the cap and continue: the rest arrives, in order, then COMPLETE.
  REQUIRE(c.update_settings(std::nullopt, std::nullopt, uint64_t(0)).ok());
  REQUIRE(c.continue_stream().ok());
  end.reset();
  while (!end && Clock::now() < deadline) {
    auto e = c.next_event(200ms);
    REQUIRE(e.ok());
    if (e->kind == client::StreamEvent::Kind::kChunk) CHECK(e->chunk_index == chunks++);
    if (e->kind == client::StreamEvent::Kind::kEnd) end = e->end;
  }
  REQUIRE(end);
  CHECK(end->reason() == wire::EndOfStream::COMPLETE);
  CHECK(chunks == item().chunk_count());
  CHECK(end->bytes_sent() == item().index().file_bytes);
}

TEST_CASE("unknown names and bad settings get an error, not a closed session", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  client::StreamClient c;
  REQUIRE(c.connect("127.0.0.1", srv.port()).ok());
  REQUIRE(c.subscribe("no-such-thing", {}).ok());
  auto e = c.next_event(5s);
  REQUIRE(e.ok());
  REQUIRE(e->kind == client::StreamEvent::Kind::kError);
  CHECK(e->error.code() == wire::Error::UNKNOWN_SEQUENCE);
  CHECK(e->error.message().find("sample") != std::string::npos);  // names what there is
  REQUIRE(c.subscribe("sample", {}, 999).ok());
  e = c.next_event(5s);
  REQUIRE(e.ok());
  CHECK(e->error.code() == wire::Error::INVALID_ARGUMENT);
  // The same connection still streams.
  REQUIRE(c.subscribe("sample", {}).ok());
  auto first = c.next_event(5s);
  REQUIRE(first.ok());
  CHECK(first->kind == client::StreamEvent::Kind::kBase);

  auto r = [&] {
    client::FetchOptions o = fetch_options(srv.port());
    o.name = "no-such-thing";
    return client::fetch(o);
  }();
  REQUIRE(!r.ok());
  CHECK(r.status().code() == ErrorCode::kInvalid);
}

// ------------------------------------------------------------------------- hostile clients

TEST_CASE("bad clients are refused one by one while another client is served", "[streaming][robustness]") {
  server::ServerOptions options = quiet_options();
  options.write_timeout = 1s;
  options.socket_send_buffer = 4096;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());

  // The well-behaved client, throttled so it spans the whole abuse below.
  auto good = std::async(std::launch::async, [&] {
    client::FetchOptions o = fetch_options(srv.port());
    o.settings.bandwidth_bps = uint64_t(double(sample_file().size()) * 8 / 2.0);
    return client::fetch(o);
  });

  {
    // Garbage: a small length with bytes that are no protobuf message.
    RawClient raw(srv.port());
    raw.send_bytes(std::string("\x00\x00\x00\x08", 4) + std::string(8, '\xFF'));
    auto m = raw.receive();
    REQUIRE(m);
    REQUIRE(m->has_error());
    CHECK(m->error().code() == wire::Error::MALFORMED);
    CHECK(m->error().fatal());
    CHECK(raw.closed_by_peer());
  }
  {
    // An oversized length prefix: refused before any body is read.
    RawClient raw(srv.port());
    raw.send_bytes("\x7F\xFF\xFF\xFF");
    auto m = raw.receive();
    REQUIRE(m);
    REQUIRE(m->has_error());
    CHECK(m->error().code() == wire::Error::FRAME_TOO_LARGE);
    CHECK(raw.closed_by_peer());
  }
  {
    // A wrong protocol version: a clear refusal.
    RawClient raw(srv.port());
    raw.hello(wire::kProtocolVersion + 41);
    auto m = raw.receive();
    REQUIRE(m);
    REQUIRE(m->has_error());
    CHECK(m->error().code() == wire::Error::VERSION_MISMATCH);
    CHECK(m->error().message().find("version") != std::string::npos);
    CHECK(raw.closed_by_peer());
  }
  {
    // A message before Hello.
    RawClient raw(srv.port());
    wire::ClientMessage m;
    m.mutable_list_catalog();
    raw.send(m);
    auto reply = raw.receive();
    REQUIRE(reply);
    CHECK(reply->error().code() == wire::Error::BAD_STATE);
    CHECK(raw.closed_by_peer());
  }
  {
    // A client that subscribes and never reads: its writes stall and the deadline closes it.
    RawClient raw(srv.port(), 4096);
    raw.hello();
    wire::ClientMessage m;
    m.mutable_subscribe()->set_name("sample");
    raw.send(m);
    CHECK(eventually([&] { return any_reason_contains(srv, "write timeout"); }, 6s));
  }
  {
    // A client that disconnects mid-stream.
    RawClient raw(srv.port());
    raw.hello();
    wire::ClientMessage m;
    m.mutable_subscribe()->set_name("sample");
    m.mutable_subscribe()->set_bandwidth_bps(50'000);
    raw.send(m);
    REQUIRE(raw.receive());  // Welcome
    REQUIRE(raw.receive());  // the first base part
    raw.socket.close();
    CHECK(eventually([&] { return any_reason_contains(srv, "disconnected mid-stream"); }, 5s));
  }

  REQUIRE(good.wait_for(20s) == std::future_status::ready);
  auto r = good.get();
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  CHECK(r->reconnects == 0);
  CHECK(same_positions(reconstruct(*r), local_decode()));
}

TEST_CASE("a silent client is closed by the handshake deadline", "[streaming][robustness]") {
  server::ServerOptions options = quiet_options();
  options.handshake_timeout = 300ms;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  RawClient raw(srv.port());
  auto m = raw.receive();
  REQUIRE(m);
  CHECK(m->error().code() == wire::Error::TIMEOUT);
  CHECK(raw.closed_by_peer());
}

TEST_CASE("a stopped server ends its sessions and refuses new ones", "[streaming][robustness]") {
  auto srv = std::make_unique<server::Server>(catalog(), quiet_options());
  REQUIRE(srv->start().ok());
  const uint16_t port = srv->port();
  client::StreamClient c;
  REQUIRE(c.connect("127.0.0.1", port).ok());
  client::StreamSettings settings;
  settings.bandwidth_bps = 50'000;
  REQUIRE(c.subscribe("sample", settings).ok());
  const auto start = Clock::now();
  srv->stop();
  CHECK(Clock::now() - start < 3s);
  // The client sees the end of the session: the server's error or the closed connection.
  Status seen;
  for (int i = 0; i < 50 && seen.ok(); ++i) {
    auto e = c.next_event(100ms);
    if (!e.ok()) seen = e.status();
  }
  CHECK(seen.code() == ErrorCode::kIo);
  srv.reset();
  client::StreamClient late;
  CHECK(!late.connect("127.0.0.1", port, 1s).ok());
}

// ------------------------------------------------------------------------- resume

TEST_CASE("resume after a dropped connection gives the uninterrupted result", "[streaming]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  for (const FrameSkip skip : {FrameSkip{}, FrameSkip{2, 4}}) {
    // Cut inside the third chunk: the client holds the base and chunks 1..2 when it drops.
    const uint64_t cut = item().rd_table()[2].end_byte + 200;
    DroppingProxy proxy(srv.port(), cut);
    client::FetchOptions o = fetch_options(proxy.port());
    o.settings.k1 = skip.k1;
    o.settings.k2 = skip.k2;
    auto r = client::fetch(o);
    INFO("k1 " << skip.k1 << " k2 " << skip.k2 << ": " << (r.ok() ? "ok" : r.status().to_string()));
    REQUIRE(r.ok());
    CHECK(r->reconnects >= 1);
    CHECK(proxy.connections() >= 2);
    CHECK(r->reason == wire::EndOfStream::COMPLETE);
    // Each chunk arrived exactly once, in order.
    REQUIRE(r->arrivals.size() == item().chunk_count());
    for (size_t i = 0; i < r->arrivals.size(); ++i) CHECK(r->arrivals[i].index == i);
    CHECK(r->arrivals.back().connection >= 1);
    CHECK(same_positions(reconstruct(*r), local_decode(skip)));
  }
}

TEST_CASE("fetch reports an unreachable server", "[streaming]") {
  // A port that was free a moment ago: nobody listens there now.
  uint16_t port = 0;
  {
    asio::io_context io;
    tcp::acceptor a(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    port = a.local_endpoint().port();
  }
  client::FetchOptions o = fetch_options(port);
  o.max_reconnects = 1;
  const auto start = Clock::now();
  auto r = client::fetch(o);
  REQUIRE(!r.ok());
  CHECK(r.status().code() == ErrorCode::kIo);
  CHECK(Clock::now() - start < 5s);
}

// ------------------------------------------------------------------------- async sessions

namespace {

// Runs `sessions` AsyncSessions on one io_context thread until all have ended (bounded).
struct AsyncRun {
  asio::io_context io;
  std::vector<std::shared_ptr<client::AsyncSession>> sessions;
  std::vector<Status> connected, closed;
  std::vector<std::vector<client::StreamEvent>> events;

  void start(int n, uint16_t port, client::AsyncOptions options, const client::StreamSettings& settings) {
    connected.assign(size_t(n), make_error(ErrorCode::kInvalid, "not called"));
    closed.assign(size_t(n), make_error(ErrorCode::kInvalid, "not called"));
    events.resize(size_t(n));
    for (int i = 0; i < n; ++i) {
      client::AsyncSession::Handlers h;
      h.on_connected = [this, i, settings](const Status& s) {
        connected[size_t(i)] = s;
        if (s.ok()) sessions[size_t(i)]->subscribe("sample", settings);
      };
      h.on_event = [this, i](client::StreamEvent& e) {
        const bool end = e.kind == client::StreamEvent::Kind::kEnd;
        events[size_t(i)].push_back(std::move(e));
        if (end) sessions[size_t(i)]->close();
      };
      h.on_closed = [this, i](const Status& s) { closed[size_t(i)] = s; };
      sessions.push_back(client::AsyncSession::create(io.get_executor(), options, std::move(h)));
      sessions.back()->connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    }
    io.run_for(20s);
  }
};

}  // namespace

TEST_CASE("async sessions receive exactly what the blocking client receives", "[streaming][async]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  // The blocking client's payloads.
  std::vector<std::vector<uint8_t>> expected;
  {
    client::StreamClient c;
    REQUIRE(c.connect("127.0.0.1", srv.port()).ok());
    REQUIRE(c.subscribe("sample", {}).ok());
    for (int i = 0; i < 1000; ++i) {
      auto e = c.next_event(2s);
      REQUIRE(e.ok());
      if (e->kind == client::StreamEvent::Kind::kEnd) break;
      if (e->kind == client::StreamEvent::Kind::kBase || e->kind == client::StreamEvent::Kind::kChunk) {
        expected.push_back(e->payload);
      }
    }
  }
  REQUIRE(expected.size() == item().chunk_count());

  AsyncRun run;
  client::AsyncOptions options;
  options.read_bytes = 1000;  // small reads: frames arrive in many pieces
  run.start(3, srv.port(), options, {});
  for (size_t s = 0; s < 3; ++s) {
    INFO("session " << s);
    CHECK(run.connected[s].ok());
    CHECK(run.closed[s].ok());  // closed by us after EndOfStream
    REQUIRE(run.events[s].size() == expected.size() + 1);
    ProgressiveDecoder decoder;
    for (size_t i = 0; i < expected.size(); ++i) {
      const auto& e = run.events[s][i];
      CHECK(e.kind == (i == 0 ? client::StreamEvent::Kind::kBase : client::StreamEvent::Kind::kChunk));
      CHECK(e.chunk_index == i);
      CHECK(e.payload_bytes == expected[i].size());
      CHECK(e.payload == expected[i]);
      if (i == 0) {
        REQUIRE(decoder.open(e.payload.data(), e.payload.size(), {}).ok());
      } else {
        REQUIRE(decoder.add_chunk(e.payload.data(), e.payload.size()).ok());
      }
    }
    CHECK(run.events[s].back().kind == client::StreamEvent::Kind::kEnd);
    CHECK(run.events[s].back().end.reason() == wire::EndOfStream::COMPLETE);
    CHECK(run.sessions[s]->payload_bytes() == item().index().file_bytes);
    Animation out;
    decoder.reconstruct(out);
    CHECK(same_positions(out, local_decode()));
  }
}

TEST_CASE("async sessions that only count bytes share one thread", "[streaming][async]") {
  server::Server srv(catalog(), quiet_options());
  REQUIRE(srv.start().ok());
  AsyncRun run;
  client::AsyncOptions options;
  options.keep_payloads = false;
  run.start(40, srv.port(), options, {});
  for (size_t s = 0; s < 40; ++s) {
    INFO("session " << s);
    CHECK(run.connected[s].ok());
    uint64_t bytes = 0;
    for (const auto& e : run.events[s]) {
      CHECK(e.payload.empty());
      bytes += e.payload_bytes;
    }
    CHECK(bytes == item().index().file_bytes);
    REQUIRE(!run.events[s].empty());
    CHECK(run.events[s].back().kind == client::StreamEvent::Kind::kEnd);
  }
}

TEST_CASE("async sessions report an unreachable server and a peer that is not a mocast server",
          "[streaming][async]") {
  asio::io_context peer_io;
  tcp::acceptor acceptor(peer_io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  const uint16_t bad_port = acceptor.local_endpoint().port();
  uint16_t free_port = 0;
  {
    tcp::acceptor a(peer_io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    free_port = a.local_endpoint().port();
  }
  // The bad peer answers Hello with a frame header announcing 16 MiB.
  std::thread peer([&] {
    tcp::socket s(peer_io);
    boost::system::error_code ec;
    acceptor.accept(s, ec);
    if (ec) return;
    const uint8_t header[4] = {0x01, 0x00, 0x00, 0x00};
    asio::write(s, asio::buffer(header), ec);
    uint8_t sink[256];
    s.read_some(asio::buffer(sink), ec);  // until the client gives up
  });
  asio::io_context io;
  Status unreachable = make_error(ErrorCode::kInvalid, "not called"), bad = unreachable;
  client::AsyncSession::Handlers h1, h2;
  h1.on_connected = [&](const Status& s) { unreachable = s; };
  h2.on_connected = [&](const Status& s) { bad = s; };
  auto a = client::AsyncSession::create(io.get_executor(), {}, h1);
  auto b = client::AsyncSession::create(io.get_executor(), {}, h2);
  const auto start = Clock::now();
  a->connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), free_port));
  b->connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), bad_port));
  io.run_for(10s);
  peer.join();
  CHECK(unreachable.code() == ErrorCode::kIo);
  CHECK(bad.code() == ErrorCode::kParse);
  CHECK(Clock::now() - start < 5s);
}

// ------------------------------------------------------------------------- abuse (issue 17)

namespace {

size_t open_fds() {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

wire::ClientMessage subscribe_message(uint64_t bandwidth_bps) {
  wire::ClientMessage m;
  m.mutable_subscribe()->set_name("sample");
  m.mutable_subscribe()->set_bandwidth_bps(bandwidth_bps);
  return m;
}

// The next message that is not stream data (Welcome, Error, ...), or nullopt.
std::optional<wire::ServerMessage> next_control(RawClient& raw) {
  for (int i = 0; i < 1000; ++i) {
    auto m = raw.receive();
    if (!m || !(m->has_base() || m->has_chunk())) return m;
  }
  return std::nullopt;
}

}  // namespace

TEST_CASE("length prefixes announcing 1 MiB cost kilobytes until the bytes come, within a server-wide cap",
          "[streaming][abuse]") {
  (void)catalog();  // encoded before the count: its threads are not this test's
  const size_t fds_before = open_fds();
  {
    server::ServerOptions options = quiet_options();
    options.max_read_buffer_bytes = 1u << 20;
    options.max_sessions_per_address = 0;  // all 260 come from 127.0.0.1
    server::Server srv(catalog(), options);
    REQUIRE(srv.start().ok());
    std::vector<std::unique_ptr<RawClient>> clients;
    for (int i = 0; i < 200; ++i) {
      clients.push_back(std::make_unique<RawClient>(srv.port()));
      clients.back()->hello();
      clients.back()->send_bytes(std::string("\x00\x10\x00\x00", 4));  // a 1 MiB frame, and nothing more
    }
    CHECK(eventually([&] { return srv.stats().read_buffer_bytes == 200 * 4096; }, 5s));
    CHECK(srv.stats().sessions_active == 200);
    // Announced: 200 MiB; held: 800 KiB. The cap (1 MiB) leaves room for 56 more.
    for (int i = 0; i < 60; ++i) {
      clients.push_back(std::make_unique<RawClient>(srv.port()));
      // Past the cap the server may close before the second write: EPIPE is an answer here.
      boost::system::error_code ec;
      asio::write(clients.back()->socket, asio::buffer(wire::encode_frame(client::hello_message("t"))), ec);
      asio::write(clients.back()->socket, asio::buffer("\x00\x10\x00\x00", 4), ec);
    }
    CHECK(eventually([&] { return any_reason_contains(srv, "receive buffers are full"); }, 5s));
    CHECK(srv.stats().read_buffer_bytes <= options.max_read_buffer_bytes);
    clients.resize(200);  // the cap is reached: the others below need a little room
    CHECK(eventually([&] { return srv.stats().read_buffer_bytes == 200 * 4096; }, 5s));
    // A body that really arrives is received whole and answered.
    {
      RawClient raw(srv.port());
      raw.hello();
      REQUIRE(raw.receive());  // Welcome
      wire::ClientMessage m;
      m.mutable_list_catalog();
      std::string frame = wire::encode_frame(m);
      raw.send_bytes(frame);
      auto reply = raw.receive();
      REQUIRE(reply);
      CHECK(reply->has_catalog());
    }
    // A well-behaved client meanwhile.
    auto r = client::fetch(fetch_options(srv.port()));
    REQUIRE(r.ok());
    CHECK(same_positions(reconstruct(*r), local_decode()));
    clients.clear();
    CHECK(eventually([&] { return srv.stats().sessions_active == 0; }, 5s));
    CHECK(srv.stats().read_buffer_bytes == 0);
  }
  CHECK(open_fds() == fds_before);  // nothing leaked, server side or client side
}

TEST_CASE("a client dribbling a frame a byte at a time is cut off by the frame deadline", "[streaming][abuse]") {
  server::ServerOptions options = quiet_options();
  options.frame_timeout = 500ms;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  RawClient raw(srv.port());
  raw.hello();
  raw.send(subscribe_message(50'000));
  const auto start = Clock::now();
  boost::system::error_code ec;
  // The header announces a 256-byte body and the body comes a byte at a time: the frame can never
  // complete within the loop, however late the watchdog runs (dribbling the header itself would
  // complete it after four bytes, a malformed empty frame if the watchdog is late under load).
  asio::write(raw.socket, asio::buffer("\x00\x00\x01\x00", 4), ec);
  for (int i = 0; i < 20 && !any_reason_contains(srv, "frame timeout"); ++i) {
    asio::write(raw.socket, asio::buffer("\x08", 1), ec);
    std::this_thread::sleep_for(200ms);
  }
  CHECK(any_reason_contains(srv, "frame not received within the frame timeout"));
  CHECK(Clock::now() - start < 3s);
}

TEST_CASE("a bandwidth below the minimum is refused, and a stream the client does not take is closed",
          "[streaming][abuse]") {
  server::ServerOptions options = quiet_options();
  options.min_bandwidth_bps = 8'000'000;
  options.rate_window = 1s;
  options.socket_send_buffer = 4096;  // so the kernel's buffers do not swallow the whole stream
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  {
    RawClient raw(srv.port());
    raw.hello();
    REQUIRE(raw.receive());  // Welcome
    raw.send(subscribe_message(1));
    auto m = raw.receive();
    REQUIRE(m);
    REQUIRE(m->has_error());
    CHECK(m->error().code() == wire::Error::INVALID_ARGUMENT);
    CHECK(m->error().message().find("below this server's minimum of 8000000") != std::string::npos);
    CHECK_FALSE(m->error().fatal());
    wire::ClientMessage update;
    update.mutable_update_settings()->set_bandwidth_bps(1000);
    raw.send(update);
    auto again = raw.receive();
    REQUIRE(again);
    CHECK(again->error().code() == wire::Error::INVALID_ARGUMENT);
  }
  {
    // Uncapped, but the client never reads: its small receive buffer fills, the stream crawls.
    RawClient raw(srv.port(), 4096);
    raw.hello();
    raw.send(subscribe_message(0));
    CHECK(eventually([&] { return any_reason_contains(srv, "bit/s over the last"); }, 6s));
  }
}

TEST_CASE("no session outlives the maximum session time", "[streaming][abuse]") {
  server::ServerOptions options = quiet_options();
  options.max_session_time = 500ms;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  RawClient raw(srv.port());
  raw.hello();
  REQUIRE(raw.receive());  // Welcome
  auto m = raw.receive();
  REQUIRE(m);
  CHECK(m->error().code() == wire::Error::TIMEOUT);
  CHECK(m->error().message().find("maximum") != std::string::npos);
}

TEST_CASE("sessions per client address are limited; other addresses are served", "[streaming][abuse]") {
  server::ServerOptions options = quiet_options();
  options.max_sessions_per_address = 3;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  std::vector<std::unique_ptr<RawClient>> held;
  for (int i = 0; i < 3; ++i) {
    held.push_back(std::make_unique<RawClient>(srv.port(), 0, "127.0.0.2"));
    held.back()->hello();
    REQUIRE(held.back()->receive());  // Welcome
  }
  RawClient fourth(srv.port(), 0, "127.0.0.2");
  auto refused = fourth.receive();
  REQUIRE(refused);
  CHECK(refused->error().code() == wire::Error::OVERLOADED);
  CHECK(refused->error().message().find("from this address") != std::string::npos);
  auto r = client::fetch(fetch_options(srv.port()));  // from 127.0.0.1
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  held.pop_back();  // a slot of 127.0.0.2 comes free
  CHECK(eventually([&] {
    RawClient again(srv.port(), 0, "127.0.0.2");
    again.hello();
    auto m = again.receive();
    return m && m->has_welcome();
  }, 3s));
}

TEST_CASE("slow sessions cannot take the reserved slots: a flood of them does not lock others out",
          "[streaming][abuse]") {
  server::ServerOptions options = quiet_options();
  options.max_sessions = 10;
  options.reserved_sessions = 4;  // at most 6 slow sessions
  options.handshake_timeout = 300ms;
  server::Server srv(catalog(), options);
  REQUIRE(srv.start().ok());
  // Ten idle sessions (Hello, then nothing) from ten addresses: before, they held every slot.
  std::vector<std::unique_ptr<RawClient>> flood;
  for (int i = 0; i < 10; ++i) {
    const std::string source = "127.0.1." + std::to_string(i + 1);
    flood.push_back(std::make_unique<RawClient>(srv.port(), 0, source.c_str()));
    flood.back()->hello();
  }
  CHECK(eventually([&] { return srv.stats().sessions_active == 6; }, 5s));
  CHECK(srv.stats().slow_sessions == 6);
  CHECK(any_reason_contains(srv, "too many slow sessions"));
  // A slow subscription is refused too while the slow slots are taken...
  {
    RawClient slow(srv.port(), 0, "127.0.2.1");
    slow.hello();
    slow.send(subscribe_message(50'000));
    auto m = next_control(slow);  // Welcome
    REQUIRE(m);
    auto e = next_control(slow);
    REQUIRE(e);
    CHECK(e->error().code() == wire::Error::OVERLOADED);
  }
  // ... and a client streaming at full speed is served.
  auto r = client::fetch(fetch_options(srv.port()));
  REQUIRE(r.ok());
  CHECK(r->reason == wire::EndOfStream::COMPLETE);
  CHECK(same_positions(reconstruct(*r), local_decode()));
}

#endif  // proto built
