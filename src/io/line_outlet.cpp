#include "underfoot/io/line_outlet.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace underfoot::io {
namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

/// Whether a process listens on the Unix socket at `a`: a non-blocking test connect. Returns 0 for
/// a stale socket (nobody listens: ECONNREFUSED) or one that went away meanwhile (ENOENT), else
/// the reason it is taken: -1 for a live listener (the connect succeeded, or its backlog is full),
/// or the errno that stopped the test (the socket cannot be checked, so it is not replaced).
int ProbeSocket(const sockaddr_un& a) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return errno;
  int result = -1;
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    if (e == ECONNREFUSED || e == ENOENT)
      result = 0;
    else if (e == EAGAIN || e == EINPROGRESS)
      result = -1;  // the backlog is full: someone listens
    else
      result = e;
  }
  ::close(fd);
  return result;
}

}  // namespace

LineOutlet::LineOutlet(LineOutletConfig config) : config_(std::move(config)) {
  if (config_.unix_socket.empty()) return;
  const std::string& path = config_.unix_socket;
  sockaddr_un a{};
  if (path.size() >= sizeof a.sun_path) {
    throw LineOutletError(fmt::format("{}: Unix socket path longer than {} bytes", path, sizeof a.sun_path - 1));
  }
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      throw LineOutletError(fmt::format("{}: exists and is not a socket; refusing to replace it", path));
    }
    const int probe = ProbeSocket(a);
    if (probe == -1) {
      throw LineOutletError(fmt::format(
          "{}: the Unix socket is in use: another process is serving it (a test connection was accepted); stop that "
          "process or choose another --unix-socket path",
          path));
    }
    if (probe > 0) {
      throw LineOutletError(
          fmt::format("{}: cannot tell whether the existing Unix socket is still in use ({}); refusing to replace it",
                      path, ErrnoText(probe)));
    }
    // Stale: nobody listens. Replace it.
    if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
      throw LineOutletError(fmt::format("{}: cannot remove the stale Unix socket: {}", path, ErrnoText(errno)));
    }
  }
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw LineOutletError(fmt::format("{}: cannot create a Unix socket: {}", path, ErrnoText(errno)));
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    // EADDRINUSE here: another process created the path between the check and the bind.
    const std::string why = ErrnoText(errno);
    ::close(listen_fd_);
    listen_fd_ = -1;
    throw LineOutletError(fmt::format("{}: cannot listen on the Unix socket: {}", path, why));
  }
  // Remember which file is ours: at exit only that one is removed.
  struct stat mine {};
  if (::lstat(path.c_str(), &mine) == 0) {
    socket_dev_ = mine.st_dev;
    socket_ino_ = mine.st_ino;
  }
  if (::listen(listen_fd_, 16) != 0) {
    const std::string why = ErrnoText(errno);
    ::close(listen_fd_);
    listen_fd_ = -1;
    ::unlink(path.c_str());
    throw LineOutletError(fmt::format("{}: cannot listen on the Unix socket: {}", path, why));
  }
}

LineOutlet::~LineOutlet() {
  for (const int c : clients_) ::close(c);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    // Remove the socket file only if it is still the one created here: never another instance's.
    struct stat st {};
    if (::lstat(config_.unix_socket.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == socket_dev_ &&
        st.st_ino == socket_ino_ && socket_ino_ != 0) {
      ::unlink(config_.unix_socket.c_str());
    }
  }
}

void LineOutlet::Poll() {
  if (listen_fd_ < 0) return;
  while (true) {
    const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c < 0) return;  // EAGAIN: nobody waiting (or EMFILE, ECONNABORTED...: try again next time)
    if (clients_.size() >= config_.max_clients) {
      ::close(c);
      ++counters_.clients_refused;
      continue;
    }
    clients_.push_back(c);
    ++counters_.clients_accepted;
  }
}

bool LineOutlet::WriteStdout(std::string_view line) {
  // write(2) directly, every byte accounted for: a short write continues, a signal (no SA_RESTART)
  // retries unless the service is stopping, a non-blocking stdout waits until it can take more.
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(STDOUT_FILENO, line.data() + done, line.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int e = n < 0 ? errno : EIO;
    if (e == EINTR) {
      if (config_.stop != nullptr && config_.stop->load()) {
        stdout_error_ = EINTR;
        return false;
      }
      continue;
    }
    if (e == EAGAIN || e == EWOULDBLOCK) {
      pollfd p{STDOUT_FILENO, POLLOUT, 0};
      (void)::poll(&p, 1, 100);
      if (config_.stop != nullptr && config_.stop->load()) {
        stdout_error_ = EINTR;
        return false;
      }
      continue;
    }
    stdout_error_ = e;
    return false;
  }
  return true;
}

bool LineOutlet::Publish(std::string_view line) {
  ++counters_.lines;
  if (config_.to_stdout) {
    if (stdout_error_ == 0 && WriteStdout(line))
      ++counters_.stdout_lines_written;
    else
      ++counters_.stdout_lines_undelivered;
  }
  for (std::size_t i = 0; i < clients_.size();) {
    const ssize_t n = ::send(clients_[i], line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(line.size())) {
      ++i;
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      ++counters_.client_lines_dropped;  // the client is slow: it misses this line
      ++i;
      continue;
    }
    // Hung up, or a partial write (the line would arrive cut): drop the client.
    ::close(clients_[i]);
    clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(i));
    ++counters_.clients_lost;
  }
  return !config_.to_stdout || stdout_error_ == 0;
}

}  // namespace underfoot::io
