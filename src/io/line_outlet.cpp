#include "underfoot/io/line_outlet.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace underfoot::io {

LineOutlet::LineOutlet(LineOutletConfig config) : config_(std::move(config)) {
  if (config_.unix_socket.empty()) return;
  const std::string& path = config_.unix_socket;
  sockaddr_un a{};
  if (path.size() >= sizeof a.sun_path) {
    throw LineOutletError(fmt::format("{}: Unix socket path longer than {} bytes", path, sizeof a.sun_path - 1));
  }
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) throw LineOutletError(fmt::format("{}: exists and is not a socket; refusing to replace it", path));
    ::unlink(path.c_str());
  }
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw LineOutletError(fmt::format("{}: cannot create a Unix socket: {}", path, std::strerror(errno)));
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 16) != 0) {
    const std::string why = std::strerror(errno);
    ::close(listen_fd_);
    listen_fd_ = -1;
    throw LineOutletError(fmt::format("{}: cannot listen on the Unix socket: {}", path, why));
  }
}

LineOutlet::~LineOutlet() {
  for (const int c : clients_) ::close(c);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(config_.unix_socket.c_str());
  }
}

void LineOutlet::Poll() {
  if (listen_fd_ < 0) return;
  while (true) {
    const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c < 0) return;  // EAGAIN: nobody waiting
    clients_.push_back(c);
    ++counters_.clients_accepted;
  }
}

bool LineOutlet::Publish(std::string_view line) {
  ++counters_.lines;
  if (config_.to_stdout && stdout_ok_) {
    if (std::fwrite(line.data(), 1, line.size(), stdout) != line.size() || std::fflush(stdout) != 0) stdout_ok_ = false;
  }
  for (std::size_t i = 0; i < clients_.size();) {
    const ssize_t n = ::send(clients_[i], line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(line.size())) {
      ++i;
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      ++counters_.client_lines_dropped;  // the client is slow: it misses this line
      ++i;
      continue;
    }
    // Hung up, or a partial write (the line would arrive cut): drop the client.
    ::close(clients_[i]);
    clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(i));
    ++counters_.clients_lost;
  }
  return !config_.to_stdout || stdout_ok_;
}

}  // namespace underfoot::io
