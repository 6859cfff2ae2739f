// Test helpers for a real nginx and for programs run as child processes (test_http.cpp,
// test_viewer.cpp). Every wait is bounded.
#pragma once

#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio.hpp>

extern char** environ;

namespace mocast::test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

inline void write_bytes(const fs::path& p, const std::vector<uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  REQUIRE(out.good());
}

inline uint16_t free_port() {
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor a(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  return a.local_endpoint().port();
}

inline bool port_open(uint16_t port) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  boost::system::error_code ec;
  s.connect({boost::asio::ip::make_address("127.0.0.1"), port}, ec);
  return !ec;
}

inline pid_t spawn(const std::vector<std::string>& args, const std::string& out_path = "/dev/null") {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, (out_path + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(rc == 0);
  return pid;
}

// Exit code of `pid`, waiting at most `limit` (then it is killed and -1 returned).
inline int wait_exit(pid_t pid, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(10ms);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A real nginx (scripts/nginx_serve.sh) serving `root()` on a free loopback port for the life of
// the object.
class Nginx {
 public:
  // Serves `files` (path under the root -> bytes; "norange/..." without Range support).
  explicit Nginx(const std::vector<std::pair<std::string, const std::vector<uint8_t>*>>& files)
      : dir_(make_dir()), port_(free_port()) {
    for (const auto& [path, bytes] : files) {
      fs::create_directories((root() / path).parent_path());
      write_bytes(root() / path, *bytes);
    }
    start();
  }
  ~Nginx() {
    stop();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void start() {
    INFO("nginx is not installed: scripts/setup.sh installs it");
    REQUIRE((fs::exists("/usr/sbin/nginx") || fs::exists("/usr/bin/nginx")));
    pid_ = spawn({"/bin/sh", std::string(MOCAST_SCRIPTS_DIR) + "/nginx_serve.sh", root().string(), (dir_ / "work").string(), std::to_string(port_)},
                 (dir_ / "nginx.out").string());
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (!port_open(port_) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(20ms);
    INFO(slurp((dir_ / "nginx.out.err").string()) << slurp((dir_ / "work" / "error.log").string()));
    REQUIRE(port_open(port_));
  }
  void stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);  // fast shutdown: open connections are cut
    wait_exit(pid_, 5s);
    pid_ = 0;
  }
  fs::path root() const { return dir_ / "root"; }
  std::string url(const std::string& path) const { return "http://127.0.0.1:" + std::to_string(port_) + "/" + path; }
  const fs::path& dir() const { return dir_; }
  uint16_t port() const { return port_; }

 private:
  static fs::path make_dir() {
    char pattern[] = "/tmp/mocast-http-test-XXXXXX";
    REQUIRE(mkdtemp(pattern) != nullptr);
    chmod(pattern, 0755);
    return pattern;
  }
  fs::path dir_;
  uint16_t port_;
  pid_t pid_ = 0;
};

}  // namespace mocast::test
