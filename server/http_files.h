// mocast-server --http PORT: the catalog's files as static byte ranges over HTTP/1.1
// (Boost.Beast, keep-alive), so that one program serves both the mocast protocol and any range
// client (mocast-fetch / mocast-view http://..., a browser). GET and HEAD of /<name>.mocast;
// one range per request (`bytes=a-b`, `bytes=a-`, `bytes=-n`) answered 206 with Content-Range,
// no Range (or several) the whole file with 200, a range past the end 416, anything else 404 /
// 405 / 400. The ETag is derived from the file's index CRC and size, so a different encode
// under the same name is seen as a changed file. The policy is the client's: the server knows
// nothing about mocast beyond the bytes.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it under C++20
#include <boost/asio.hpp>

#include "common/status.h"
#include "server/catalog.h"

namespace mocast::server {

class HttpFileServer {
 public:
  // `catalog` must outlive the server; handlers run on `io`'s threads.
  HttpFileServer(const Catalog& catalog, boost::asio::io_context& io);
  ~HttpFileServer();
  // Binds and starts accepting. kIo when the address cannot be bound.
  Status start(const std::string& listen, uint16_t port);
  uint16_t port() const { return port_; }
  // Closes the acceptor (call on an io thread); open connections end with the io_context.
  void stop();

 private:
  void accept_next();
  const Catalog& catalog_;
  boost::asio::io_context& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  uint16_t port_ = 0;
};

}  // namespace mocast::server
