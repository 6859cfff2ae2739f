#include "client/http_stream.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>

#include <curl/curl.h>

#include "codec/chunk_filter.h"
#include "codec/container.h"
#include "codec/decoder.h"
#include "codec/stream_policy.h"
#include "proto/stream_end.h"

namespace mocast::client {

using Clock = std::chrono::steady_clock;

namespace {

// The first request: header and index of up to 169 sections in one range.
constexpr uint64_t kIndexProbeBytes = 4096;
// A CHNK header with its lane table: 3 varints, the flags, 2 varints, 17 varints (<= 10 bytes
// each) fit in 256 bytes.
constexpr uint64_t kChunkHeaderProbeBytes = 256;

double now_seconds() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

void global_init() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return {};
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// Network failures worth a reconnect; anything else from curl is final.
bool is_network_error(CURLcode code) {
  switch (code) {
    case CURLE_COULDNT_CONNECT:
    case CURLE_COULDNT_RESOLVE_HOST:
    case CURLE_OPERATION_TIMEDOUT:
    case CURLE_PARTIAL_FILE:
    case CURLE_RECV_ERROR:
    case CURLE_SEND_ERROR:
    case CURLE_GOT_NOTHING:
    case CURLE_HTTP2:
    case CURLE_HTTP2_STREAM: return true;
    default: return false;
  }
}

}  // namespace

bool is_http_url(const std::string& text) { return text.rfind("http://", 0) == 0 || text.rfind("https://", 0) == 0; }

std::string url_sequence_name(const std::string& url) {
  std::string path = url.substr(0, url.find_first_of("?#"));
  const size_t slash = path.find_last_of('/');
  std::string file = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = file.rfind('.');
  return dot == std::string::npos || dot == 0 ? file : file.substr(0, dot);
}

struct HttpChunkStream::Impl {
  std::string url;
  std::chrono::milliseconds connect_timeout, stall_timeout;
  CURL* curl = nullptr;
  bool is_connected = false;
  Clock::time_point last_receive = Clock::now();
  TransportStats stats;

  // What the file is, learnt once and kept across reconnects.
  std::string validator;  // ETag, else Last-Modified, of the first response
  uint64_t total_bytes = 0;
  bool indexed = false;
  ContainerIndex index;
  std::vector<uint8_t> head;  // the file's first bytes: the index, then the whole base packet
  bool described = false;
  StreamDescription description;
  std::map<uint32_t, std::pair<ChunkHeader, std::vector<uint8_t>>> chunk_heads;  // header, first bytes

  // The run.
  StreamSettings settings;
  FrameSkip skip;
  StreamRun run;
  bool end_reported = true;
  TokenBucket pace;

  // The response being received.
  long status = 0;
  std::string etag, last_modified, content_range;
  std::vector<uint8_t>* sink = nullptr;
  uint64_t body_limit = 0;
  bool refused = false;  // the write callback cut the transfer (not a 206, or too long)
  bool paced = false;
  std::atomic<bool> interrupted{false};

  ~Impl() {
    if (curl) curl_easy_cleanup(curl);
  }

  static size_t on_header(char* data, size_t size, size_t count, void* user) {
    Impl& m = *static_cast<Impl*>(user);
    const std::string line(data, size * count);
    if (line.rfind("HTTP/", 0) == 0) {
      // A new status line (after a redirect or a 100 Continue): forget the previous headers.
      m.status = 0;
      const size_t sp = line.find(' ');
      if (sp != std::string::npos) m.status = std::strtol(line.c_str() + sp + 1, nullptr, 10);
      m.etag.clear();
      m.last_modified.clear();
      m.content_range.clear();
    } else if (const size_t colon = line.find(':'); colon != std::string::npos) {
      const std::string name = lower(trim(line.substr(0, colon)));
      const std::string value = trim(line.substr(colon + 1));
      if (name == "etag") m.etag = value;
      else if (name == "last-modified") m.last_modified = value;
      else if (name == "content-range") m.content_range = value;
    }
    return size * count;
  }

  static size_t on_body(char* data, size_t size, size_t count, void* user) {
    Impl& m = *static_cast<Impl*>(user);
    const size_t n = size * count;
    if (m.interrupted) return 0;
    if (m.status != 206 || m.sink->size() + n > m.body_limit) {
      m.refused = true;
      return 0;  // cut the transfer: a 200 would send the whole file
    }
    m.sink->insert(m.sink->end(), data, data + n);
    m.last_receive = Clock::now();
    if (m.paced && !m.pace.unlimited()) {
      // Client-side pacing: a read that ran ahead of the cap waits here, so the socket's
      // receive window fills and the server slows down.
      const double now = now_seconds();
      m.pace.take(double(n), now);
      const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(std::max(0.0, -m.pace.tokens(now)) / m.pace.rate()));
      while (Clock::now() < until && !m.interrupted) {
        std::this_thread::sleep_for(std::min<Clock::duration>(until - Clock::now(), std::chrono::milliseconds(10)));
      }
    }
    return n;
  }

  static int on_progress(void* user, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
    return static_cast<Impl*>(user)->interrupted ? 1 : 0;
  }

  void reset_handle() {
    global_init();
    if (curl) curl_easy_cleanup(curl);  // drops the kept-alive connection
    curl = curl_easy_init();
  }

  // GET bytes [begin, end) of the file into `out` (appended). `allow_short`: the probe of the
  // first bytes, which may run past a small file's end.
  Status get(uint64_t begin, uint64_t end, std::vector<uint8_t>& out, bool allow_short, bool pace_it) {
    if (!curl) reset_handle();
    if (!curl) return make_error(ErrorCode::kIo, "cannot start libcurl");
    const std::string range = std::to_string(begin) + "-" + std::to_string(end - 1);
    curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
    curl_easy_setopt(curl, CURLOPT_RANGE, range.c_str());
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_FOLLOWLOCATION, 1L);
    curl_easy_setopt(curl, CURLOPT_MAXREDIRS, 5L);
    curl_easy_setopt(curl, CURLOPT_USERAGENT, "mocast-client");
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, long(connect_timeout.count()));
    // A transfer slower than 1 byte/s for the stall timeout is a dead connection.
    curl_easy_setopt(curl, CURLOPT_LOW_SPEED_LIMIT, 1L);
    curl_easy_setopt(curl, CURLOPT_LOW_SPEED_TIME, long(std::max<int64_t>(1, stall_timeout.count() / 1000)));
    curl_easy_setopt(curl, CURLOPT_TCP_NODELAY, 1L);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, &Impl::on_header);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, this);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, &Impl::on_body);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, this);
    curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, &Impl::on_progress);
    curl_easy_setopt(curl, CURLOPT_XFERINFODATA, this);
    curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
    if (interrupted) return make_error(ErrorCode::kIo, "interrupted");
    std::vector<uint8_t> body;
    body.reserve(size_t(end - begin));
    sink = &body;
    body_limit = end - begin;
    refused = false;
    status = 0;
    paced = pace_it;
    char error[CURL_ERROR_SIZE] = {0};
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
    const CURLcode code = curl_easy_perform(curl);
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, nullptr);
    sink = nullptr;
    ++stats.requests;
    long header_size = 0, request_size = 0;
    curl_easy_getinfo(curl, CURLINFO_HEADER_SIZE, &header_size);
    curl_easy_getinfo(curl, CURLINFO_REQUEST_SIZE, &request_size);
    stats.header_bytes += uint64_t(std::max(0L, header_size) + std::max(0L, request_size));
    stats.body_bytes += body.size();
    const std::string what = url + " (bytes " + range + ")";
    if (interrupted) return make_error(ErrorCode::kIo, "interrupted");

    if (status != 0 && status != 206) {
      if (status == 200) {
        return make_error(ErrorCode::kUnsupported, "the server ignored the Range request and answered HTTP 200 with "
                                                   "the whole file: " + url + " cannot be streamed progressively");
      }
      if (status == 416) {
        return make_error(ErrorCode::kTruncated, "HTTP 416 for " + what + ": the file is shorter than its index says");
      }
      if (status >= 500) return make_error(ErrorCode::kIo, "HTTP " + std::to_string(status) + " for " + what);
      return make_error(ErrorCode::kInvalid, "HTTP " + std::to_string(status) + " for " + url);
    }
    if (code != CURLE_OK && !(code == CURLE_WRITE_ERROR && refused)) {
      const std::string message = std::string(error[0] ? error : curl_easy_strerror(code)) + " (" + what + ")";
      if (is_network_error(code)) return make_error(ErrorCode::kIo, message);
      return make_error(code == CURLE_URL_MALFORMAT || code == CURLE_UNSUPPORTED_PROTOCOL ? ErrorCode::kUsage
                                                                                          : ErrorCode::kIo,
                        message);
    }
    if (refused) {
      return make_error(ErrorCode::kCorrupt, "the server sent more than the " + std::to_string(end - begin) +
                                                 " bytes asked for in " + what);
    }
    // Content-Range: bytes a-b/total. The same file must answer every request.
    unsigned long long a = 0, b = 0, total = 0;
    if (std::sscanf(content_range.c_str(), "bytes %llu-%llu/%llu", &a, &b, &total) != 3 || a != begin || b < a) {
      return make_error(ErrorCode::kCorrupt, "bad Content-Range '" + content_range + "' for " + what);
    }
    const std::string tag = !etag.empty() ? "ETag " + etag : !last_modified.empty() ? "Last-Modified " + last_modified : "";
    if (!validator.empty() || total_bytes != 0) {
      if (tag != validator || total != total_bytes) {
        return make_error(ErrorCode::kCorrupt, "the file changed between requests (" +
                                                   (validator.empty() ? "no validator" : validator) + ", " +
                                                   std::to_string(total_bytes) + " bytes, then " +
                                                   (tag.empty() ? "none" : tag) + ", " + std::to_string(total) +
                                                   " bytes): " + url);
      }
    } else {
      validator = tag;
      total_bytes = total;
    }
    const uint64_t want = allow_short ? std::min<uint64_t>(end, total) - begin : end - begin;
    if (body.size() != b - a + 1 || body.size() < want) {
      return make_error(ErrorCode::kTruncated, "truncated response: " + std::to_string(body.size()) + " of " +
                                                   std::to_string(end - begin) + " bytes for " + what + " (the file has " +
                                                   std::to_string(total) + ")");
    }
    out.insert(out.end(), body.begin(), body.end());
    return {};
  }

  // Header and index: one range request (two for an index beyond the probe).
  Status read_index() {
    if (indexed) return {};
    head.clear();
    MOCAST_RETURN_IF_ERROR(get(0, kIndexProbeBytes, head, true, false));
    StatusOr<size_t> need = container_header_size(head.data(), head.size());
    if (!need.ok()) return need.status().with_context(url + " is not a mocast stream");
    if (*need > head.size()) MOCAST_RETURN_IF_ERROR(get(head.size(), *need, head, false, false));
    StatusOr<ContainerIndex> read = read_container_index(head.data(), head.size());
    if (!read.ok()) return read.status().with_context(url + " is not a mocast stream");
    if (read->file_bytes > total_bytes) {
      return make_error(ErrorCode::kTruncated, url + " has " + std::to_string(total_bytes) + " bytes, its index says " +
                                                   std::to_string(read->file_bytes) + " (a truncated file)");
    }
    index = std::move(read).value();
    indexed = true;
    return {};
  }

  uint32_t chunk_count() const { return uint32_t(index.chunk_sections.size()); }
  const SectionEntry& section(uint32_t c) const { return index.sections[index.chunk_sections[c]]; }

  Status read_chunk_head(uint32_t c) {
    if (chunk_heads.count(c)) return {};
    const SectionEntry& e = section(c);
    std::vector<uint8_t> bytes;
    MOCAST_RETURN_IF_ERROR(get(e.offset, e.offset + std::min(e.length, kChunkHeaderProbeBytes), bytes, false, true));
    StatusOr<ChunkHeader> h = read_chunk_header(bytes.data(), bytes.size(), description.layout.units().size());
    if (!h.ok()) return h.status().with_context("chunk " + std::to_string(c) + " of " + url);
    uint64_t lanes = 0;
    for (uint64_t n : h->lane_bytes) lanes += n;
    if (h->flags != 0 || h->data_offset + lanes != e.length) {
      return make_error(ErrorCode::kCorrupt, "chunk " + std::to_string(c) + " of " + url +
                                                 ": lane table does not match its length");
    }
    chunk_heads.erase(chunk_heads.begin(), chunk_heads.lower_bound(c));  // only the next ones are ever needed
    chunk_heads[c] = {*h, std::move(bytes)};
    return {};
  }

  uint64_t payload_size(uint32_t c) {
    if (c == 0) return index.base_end;
    const SectionEntry& e = section(c);
    if (!skip.active()) return e.length;
    auto it = chunk_heads.find(c);
    return it == chunk_heads.end() ? e.length : sent_chunk_size(it->second.first, e.length, skip);
  }

  StatusOr<std::vector<uint8_t>> fetch_payload(uint32_t c) {
    if (c == 0) {
      if (head.size() < index.base_end) MOCAST_RETURN_IF_ERROR(get(head.size(), index.base_end, head, false, true));
      std::vector<uint8_t> base(head.begin(), head.begin() + ptrdiff_t(index.base_end));
      if (!described) {
        StatusOr<StreamDescription> d = describe_stream(base.data(), base.size());
        if (!d.ok()) return d.status().with_context(url);
        description = std::move(d).value();
        described = true;
        set_kg();
      }
      return base;
    }
    if (!described) return make_error(ErrorCode::kInvalid, "chunk " + std::to_string(c) + " asked before the base packet");
    const SectionEntry& e = section(c);
    std::vector<uint8_t> bytes;
    if (!skip.active()) {
      MOCAST_RETURN_IF_ERROR(get(e.offset, e.offset + e.length, bytes, false, true));
      return bytes;
    }
    // Frame skipping: the header, then only the lanes this session receives.
    MOCAST_RETURN_IF_ERROR(read_chunk_head(c));
    const auto& [header, first] = chunk_heads[c];
    std::vector<uint8_t> section_bytes(size_t(e.length), 0);
    std::copy(first.begin(), first.end(), section_bytes.begin());
    for (const ByteRange& r : sent_chunk_ranges(header, e.length, skip)) {
      const uint64_t from = std::max<uint64_t>(r.begin, first.size());
      if (from >= r.end) continue;
      bytes.clear();
      MOCAST_RETURN_IF_ERROR(get(e.offset + from, e.offset + r.end, bytes, false, true));
      std::copy(bytes.begin(), bytes.end(), section_bytes.begin() + ptrdiff_t(from));
    }
    std::vector<uint8_t> payload = sent_chunk(section_bytes.data(), e.length, header, skip);
    chunk_heads.erase(c);
    return payload;
  }

  void set_kg() {
    std::vector<float> kg;
    for (const RdEntry& r : description.rd_table) kg.push_back(r.kg_error);
    run.set_kg_after(std::move(kg));
  }

  void set_pace() {
    const double rate = double(settings.bandwidth_bps) / 8.0;
    pace.set_rate(rate, rate > 0 ? pacing_slice_bytes(rate) : 1.0, now_seconds());
  }
};

HttpChunkStream::HttpChunkStream(std::string url, std::chrono::milliseconds connect_timeout,
                                 std::chrono::milliseconds stall_timeout)
    : impl_(std::make_unique<Impl>()) {
  impl_->url = std::move(url);
  impl_->connect_timeout = connect_timeout;
  impl_->stall_timeout = stall_timeout;
}

HttpChunkStream::~HttpChunkStream() = default;

Status HttpChunkStream::start(const StreamSettings& settings, uint32_t from_chunk) {
  Impl& m = *impl_;
  m.settings = settings;
  m.skip = FrameSkip{std::max(1u, settings.k1), std::max(1u, settings.k2)};
  m.set_pace();
  m.is_connected = true;
  m.last_receive = Clock::now();
  // Known already (a resume): one byte checks that the server is back and the file unchanged.
  std::vector<uint8_t> probe;
  if (Status s = m.indexed ? m.get(0, 1, probe, false, false) : m.read_index(); !s.ok()) {
    if (s.code() == ErrorCode::kIo) m.is_connected = false;
    return s;
  }
  if (from_chunk > m.chunk_count() || (from_chunk > 0 && !m.described)) {
    return make_error(ErrorCode::kInvalid, "cannot resume " + m.url + " from chunk " + std::to_string(from_chunk));
  }
  m.run = StreamRun(m.chunk_count(), StreamLimits{settings.target_kg, settings.byte_budget}, from_chunk);
  if (m.described) m.set_kg();
  m.end_reported = false;
  return {};
}

StatusOr<StreamEvent> HttpChunkStream::next_event(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  if (!m.is_connected) return make_error(ErrorCode::kIo, "not connected");
  StreamEvent event;
  if (!m.run.active()) {
    if (!m.end_reported) {
      m.end_reported = true;
      event.kind = StreamEvent::Kind::kEnd;
      event.end.set_reason(wire::to_wire(m.run.end_reason()));
      event.end.set_bytes_sent(m.run.bytes_sent());
      event.end.set_chunks_sent(m.run.chunks_sent());
      event.end.set_next_chunk(m.run.next_chunk());
      return event;
    }
    std::this_thread::sleep_for(std::min(timeout, std::chrono::milliseconds(20)));
    return event;
  }
  const auto drop_on_io = [&](Status s) {
    if (s.code() == ErrorCode::kIo) {
      m.is_connected = false;
      m.reset_handle();
    }
    return s;
  };
  const uint32_t next = m.run.next_chunk();
  // The budget rule needs the size of what the session would receive: with frame skipping that
  // takes the chunk's lane table.
  if (m.run.limits().byte_budget > 0 && m.skip.active() && next > 0 && next < m.chunk_count()) {
    if (Status s = m.read_chunk_head(next); !s.ok()) return drop_on_io(s);
  }
  if (m.run.next([&](uint32_t c) { return m.payload_size(c); }) != StreamEnd::kNone) return next_event(timeout);
  StatusOr<std::vector<uint8_t>> payload = m.fetch_payload(next);
  if (!payload.ok()) return drop_on_io(payload.status());
  event.kind = next == 0 ? StreamEvent::Kind::kBase : StreamEvent::Kind::kChunk;
  event.chunk_index = next;
  event.kg_after = m.run.kg_after(next);
  event.significant_fraction = m.description.rd_table[next].significant_fraction;
  event.payload = std::move(payload).value();
  m.run.sent(event.payload.size());
  return event;
}

Status HttpChunkStream::stop() {
  impl_->run.request_stop();
  return {};
}

Status HttpChunkStream::continue_stream() {
  if (!impl_->run.active()) impl_->end_reported = false;
  impl_->run.continue_run();
  return {};
}

Status HttpChunkStream::update_settings(std::optional<double> target_kg, std::optional<uint64_t> byte_budget,
                                        std::optional<uint64_t> bandwidth_bps) {
  Impl& m = *impl_;
  if (target_kg) m.run.limits().target_kg = m.settings.target_kg = *target_kg;
  if (byte_budget) m.run.limits().byte_budget = m.settings.byte_budget = *byte_budget;
  if (bandwidth_bps) {
    m.settings.bandwidth_bps = *bandwidth_bps;
    m.set_pace();
  }
  return {};
}

void HttpChunkStream::close() {
  impl_->is_connected = false;
  if (impl_->curl) {
    curl_easy_cleanup(impl_->curl);
    impl_->curl = nullptr;
  }
}

void HttpChunkStream::interrupt() { impl_->interrupted = true; }

bool HttpChunkStream::connected() const { return impl_->is_connected; }
Clock::time_point HttpChunkStream::last_receive_time() const { return impl_->last_receive; }
std::string HttpChunkStream::where() const { return impl_->url; }
TransportStats HttpChunkStream::stats() const { return impl_->stats; }

}  // namespace mocast::client
