#include "underfoot/io/byte_source.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <string_view>

namespace underfoot::io {
namespace {

std::string Errno() { return std::strerror(errno); }

int ParsePort(std::string_view s, const std::string& spec) {
  int port = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), port);
  if (ec != std::errc() || p != s.data() + s.size() || port < 1 || port > 65535) {
    throw ByteSourceError(
        fmt::format("{}: '{}' is not a UDP port 1..65535 (expected udp:PORT or udp:ADDRESS:PORT)", spec, s));
  }
  return port;
}

}  // namespace

unsigned BaudConstant(int baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    case 3000000:
      return B3000000;
    case 4000000:
      return B4000000;
    default:
      throw ByteSourceError(
          fmt::format("baud rate {} is not one termios supports (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, "
                      "230400, 460800, 500000, "
                      "921600, 1000000, 2000000, 3000000, 4000000)",
                      baud));
  }
}

ByteSource::ByteSource(ByteSourceConfig config) : config_(std::move(config)) {
  const std::string& spec = config_.spec;
  if (config_.max_datagram_bytes < 1) {
    throw ByteSourceError(fmt::format("{}: the datagram limit must be at least 1 byte", spec));
  }
  if (config_.reconnect_ms < 1)
    throw ByteSourceError(fmt::format("{}: reconnect interval {} ms must be at least 1", spec, config_.reconnect_ms));
  if (spec == "-") {
    kind_ = ByteSourceKind::kStandardInput;
    name_ = "<stdin>";
    fd_ = STDIN_FILENO;
    owns_fd_ = false;
    counters_.connects = 1;
    return;
  }
  if (spec.rfind("udp:", 0) == 0) {
    kind_ = ByteSourceKind::kUdp;
    std::string_view rest(spec);
    rest.remove_prefix(4);
    std::string address = "127.0.0.1";
    const auto colon = rest.rfind(':');
    if (colon != std::string_view::npos) {
      address = std::string(rest.substr(0, colon));
      rest.remove_prefix(colon + 1);
    }
    const int port = ParsePort(rest, spec);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1) {
      throw ByteSourceError(fmt::format("{}: '{}' is not an IPv4 address", spec, address));
    }
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw ByteSourceError(fmt::format("{}: cannot create a UDP socket: {}", spec, Errno()));
    owns_fd_ = true;
    int buffer = 4 << 20;  // room for bursts while a recognition is computed
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
      const std::string why = Errno();
      CloseFd();
      throw ByteSourceError(fmt::format("{}: cannot bind UDP {}:{}: {}", spec, address, port, why));
    }
    name_ = fmt::format("udp:{}:{}", address, port);
    counters_.connects = 1;
    return;
  }
  name_ = spec;
  struct stat st {};
  if (::stat(spec.c_str(), &st) != 0)
    throw ByteSourceError(fmt::format("{}: cannot open the input: {}", spec, Errno()));
  if (S_ISCHR(st.st_mode)) {
    kind_ = ByteSourceKind::kDevice;
    try {
      (void)BaudConstant(config_.baud);  // a bad rate is refused before anything is opened
    } catch (const ByteSourceError& e) {
      throw ByteSourceError(fmt::format("{}: {}", spec, e.what()));
    }
    OpenDevice();
    if (fd_ < 0) throw ByteSourceError(fmt::format("{}: cannot open the device: {}", spec, Errno()));
    return;
  }
  if (S_ISDIR(st.st_mode))
    throw ByteSourceError(fmt::format("{}: is a directory, expected a file, a device, '-' or udp:PORT", spec));
  kind_ = ByteSourceKind::kFile;
  fd_ = ::open(spec.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw ByteSourceError(fmt::format("{}: cannot open the input: {}", spec, Errno()));
  owns_fd_ = true;
  counters_.connects = 1;
}

ByteSource::~ByteSource() { CloseFd(); }

void ByteSource::CloseFd() {
  if (fd_ >= 0 && owns_fd_) ::close(fd_);
  fd_ = -1;
}

void ByteSource::OpenDevice() {
  const int fd = ::open(config_.spec.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return;
  if (::isatty(fd)) {
    termios t{};
    if (::tcgetattr(fd, &t) == 0) {
      ::cfmakeraw(&t);
      t.c_cflag |= CLOCAL | CREAD;
      t.c_cc[VMIN] = 0;
      t.c_cc[VTIME] = 0;
      const auto speed = static_cast<speed_t>(BaudConstant(config_.baud));
      ::cfsetispeed(&t, speed);
      ::cfsetospeed(&t, speed);
      ::tcsetattr(fd, TCSANOW, &t);
    }
  }
  fd_ = fd;
  owns_fd_ = true;
  ++counters_.connects;
}

ReadResult ByteSource::Read(std::span<std::uint8_t> buffer, std::chrono::milliseconds timeout) {
  if (fd_ < 0) {
    // A device that went away: try to reopen it at the configured interval.
    const auto now = std::chrono::steady_clock::now();
    if (now < next_attempt_) {
      const auto wait = std::min(timeout, std::chrono::duration_cast<std::chrono::milliseconds>(next_attempt_ - now));
      ::poll(nullptr, 0, static_cast<int>(wait.count()) + 1);
      return {};
    }
    OpenDevice();
    if (fd_ < 0) {
      ++counters_.reopen_attempts;
      next_attempt_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reconnect_ms);
      return {};
    }
    return {ReadEvent::kReconnected, 0};
  }
  pollfd p{fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (ready < 0) return {};  // EINTR: a signal; the caller looks at its flags
  if (ready == 0) return {};
  ssize_t n = 0;
  if (kind_ == ByteSourceKind::kUdp) {
    // One datagram. UDP never ends by itself: anyone who reaches the port can send an empty or a
    // huge datagram, and neither may end or confuse the input. MSG_TRUNC makes recv return the
    // datagram's real size, so one larger than the limit is seen as such and dropped whole.
    const std::size_t limit = std::min(buffer.size(), config_.max_datagram_bytes);
    n = ::recv(fd_, buffer.data(), limit, MSG_TRUNC | MSG_DONTWAIT);
    if (n < 0) return {};  // EAGAIN, EINTR, or a pending socket error (cleared by the read)
    if (n == 0) {
      ++counters_.empty_datagrams;
      return {};
    }
    if (static_cast<std::size_t>(n) > limit) {
      ++counters_.oversize_datagrams;
      counters_.oversize_bytes += static_cast<std::uint64_t>(n);
      return {};
    }
    ++counters_.datagrams;
  } else {
    n = ::read(fd_, buffer.data(), buffer.size());
  }
  if (n > 0) {
    counters_.bytes += static_cast<std::uint64_t>(n);
    return {ReadEvent::kData, static_cast<std::size_t>(n)};
  }
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return {};
  if (kind_ != ByteSourceKind::kDevice) return {ReadEvent::kEnd, 0};
  // EOF, EIO, ENXIO or a hang-up on a device: it went away.
  CloseFd();
  ++counters_.disconnects;
  next_attempt_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reconnect_ms);
  return {ReadEvent::kDisconnected, 0};
}

}  // namespace underfoot::io
