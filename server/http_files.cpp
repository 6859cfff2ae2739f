#include "server/http_files.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace mocast::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using boost::system::error_code;

namespace {

constexpr auto kTimeout = std::chrono::seconds(30);  // a request, or a response's write

// "bytes=a-b" | "bytes=a-" | "bytes=-n" of a `size`-byte file -> [begin, end); false when it is
// not one satisfiable range (several ranges fall back to the whole file, as RFC 9110 allows).
enum class Range { kNone, kOne, kUnsatisfiable };
Range parse_range(const std::string& value, uint64_t size, uint64_t* begin, uint64_t* end) {
  if (value.rfind("bytes=", 0) != 0 || value.find(',') != std::string::npos) return Range::kNone;
  unsigned long long a = 0, b = 0;
  const char* spec = value.c_str() + 6;
  char tail = 0;
  if (std::sscanf(spec, "-%llu%c", &a, &tail) == 1) {
    if (a == 0) return Range::kUnsatisfiable;
    *begin = size - std::min<uint64_t>(a, size);
    *end = size;
  } else if (std::sscanf(spec, "%llu-%llu%c", &a, &b, &tail) == 2) {
    if (b < a || a >= size) return Range::kUnsatisfiable;
    *begin = a;
    *end = std::min<uint64_t>(b + 1, size);
  } else if (std::sscanf(spec, "%llu-%c", &a, &tail) == 1) {
    if (a >= size) return Range::kUnsatisfiable;
    *begin = a;
    *end = size;
  } else {
    return Range::kNone;
  }
  return size == 0 ? Range::kUnsatisfiable : Range::kOne;
}

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(asio::ip::tcp::socket socket, const Catalog& catalog) : stream_(std::move(socket)), catalog_(catalog) {}
  void start() { read(); }

 private:
  void read() {
    request_ = {};
    stream_.expires_after(kTimeout);
    http::async_read(stream_, buffer_, request_, [self = shared_from_this()](error_code ec, size_t) {
      if (ec) return self->close();
      self->respond();
    });
  }

  // `prepare`: set Content-Length from the body (not for HEAD, which states the GET's length).
  template <class Body>
  void send(std::shared_ptr<http::response<Body>> response, bool prepare = true) {
    response->set(http::field::server, "mocast-server");
    response->keep_alive(request_.keep_alive());
    if (prepare) response->prepare_payload();
    stream_.expires_after(kTimeout);
    http::async_write(stream_, *response, [self = shared_from_this(), response](error_code ec, size_t) {
      if (ec || !response->keep_alive()) return self->close();
      self->read();
    });
  }

  void error(http::status status) {
    auto r = std::make_shared<http::response<http::string_body>>(status, request_.version());
    r->set(http::field::content_type, "text/plain");
    if (request_.method() != http::verb::head) r->body() = std::string(http::obsolete_reason(status)) + "\n";
    send(r);
  }

  void respond() {
    if (request_.method() != http::verb::get && request_.method() != http::verb::head) {
      return error(http::status::method_not_allowed);
    }
    std::string target(request_.target());
    target = target.substr(0, target.find_first_of("?#"));
    const std::string suffix = ".mocast";
    const CatalogItem* item = nullptr;
    if (target.size() > suffix.size() + 1 && target[0] == '/' &&
        target.compare(target.size() - suffix.size(), suffix.size(), suffix) == 0) {
      item = catalog_.find(target.substr(1, target.size() - 1 - suffix.size()));
    }
    if (!item) return error(http::status::not_found);
    const std::vector<uint8_t>& file = item->file();
    const uint64_t size = file.size();
    uint64_t begin = 0, end = size;
    const Range range = request_.count(http::field::range)
                            ? parse_range(std::string(request_[http::field::range]), size, &begin, &end)
                            : Range::kNone;
    if (range == Range::kUnsatisfiable) {
      auto r = std::make_shared<http::response<http::string_body>>(http::status::range_not_satisfiable,
                                                                   request_.version());
      r->set(http::field::content_range, "bytes */" + std::to_string(size));
      return send(r);
    }
    const auto fill = [&](auto& r) {
      r.result(range == Range::kOne ? http::status::partial_content : http::status::ok);
      r.version(request_.version());
      r.set(http::field::content_type, "application/octet-stream");
      r.set(http::field::accept_ranges, "bytes");
      char etag[40];
      std::snprintf(etag, sizeof(etag), "\"%08x-%llx\"", item->index().sections.empty() ? 0u : item->index().sections[0].crc,
                    (unsigned long long)size);
      r.set(http::field::etag, etag);
      if (range == Range::kOne) {
        r.set(http::field::content_range,
              "bytes " + std::to_string(begin) + "-" + std::to_string(end - 1) + "/" + std::to_string(size));
      }
    };
    if (request_.method() == http::verb::head) {
      auto r = std::make_shared<http::response<http::empty_body>>();
      fill(*r);
      r->content_length(end - begin);
      return send(r, false);
    }
    using Span = http::span_body<const char>;
    auto r = std::make_shared<http::response<Span>>();
    fill(*r);
    r->body() = Span::value_type(reinterpret_cast<const char*>(file.data()) + begin, size_t(end - begin));
    send(r);
  }

  void close() {
    error_code ec;
    stream_.socket().shutdown(asio::ip::tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  beast::tcp_stream stream_;
  const Catalog& catalog_;
  beast::flat_buffer buffer_;
  http::request<http::empty_body> request_;
};

}  // namespace

HttpFileServer::HttpFileServer(const Catalog& catalog, asio::io_context& io)
    : catalog_(catalog), io_(io), acceptor_(io) {}

HttpFileServer::~HttpFileServer() = default;

Status HttpFileServer::start(const std::string& listen, uint16_t port) {
  error_code ec;
  const asio::ip::address address = asio::ip::make_address(listen, ec);
  if (ec) return make_error(ErrorCode::kUsage, "bad listen address '" + listen + "'");
  const asio::ip::tcp::endpoint endpoint(address, port);
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot listen (HTTP) on " + listen + ":" + std::to_string(port) + ": " + ec.message());
  port_ = acceptor_.local_endpoint().port();
  accept_next();
  return {};
}

void HttpFileServer::stop() {
  error_code ec;
  acceptor_.close(ec);
}

void HttpFileServer::accept_next() {
  acceptor_.async_accept(asio::make_strand(io_), [this](error_code ec, asio::ip::tcp::socket socket) {
    if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
    if (!ec) {
      socket.set_option(asio::ip::tcp::no_delay(true), ec);
      std::make_shared<Connection>(std::move(socket), catalog_)->start();
    }
    accept_next();
  });
}

}  // namespace mocast::server
