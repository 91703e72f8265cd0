#pragma once
/// Where a live stream's bytes come from (docs/stream.md, "Inputs"): standard input, a file, a
/// serial device (termios raw mode at a chosen baud rate; a pseudo-terminal works the same), or a
/// UDP port. A device that disappears (unplugged, EOF, EIO, hang-up) is closed and reopened by
/// path every `reconnect_ms` until it is back; a file or standard input ends at its end; a UDP
/// port never ends: an empty datagram or one larger than `max_datagram_bytes` is counted and
/// ignored, so nothing a remote peer sends can end the input. All waits are bounded, so the caller
/// can react to signals in between.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

namespace underfoot::io {

/// Thrown when a source cannot be opened at all (the message names it and says why).
class ByteSourceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The default UDP datagram limit, 16 KiB: four of the longest text lines (4096 bytes), 64 of the
/// largest binary frames (253 bytes); a sender on Ethernet keeps datagrams under 1472 bytes anyway.
inline constexpr std::size_t kMaxDatagramBytes = 16384;

struct ByteSourceConfig {
  /// "-" (standard input), "udp:PORT" (127.0.0.1), "udp:ADDRESS:PORT" (an IPv4 address), or a path:
  /// a character device (serial port, pty) is a device, anything else is read as a file.
  std::string spec = "-";
  /// Serial line speed; applied to a terminal device (ignored by a pty, files and UDP).
  int baud = 115200;
  /// Delay between attempts to reopen a device that went away.
  int reconnect_ms = 200;
  /// UDP: the largest datagram accepted (bytes). A larger one is dropped whole and counted
  /// (`oversize_datagrams`): its real size is known from MSG_TRUNC, so it is never read cut.
  std::size_t max_datagram_bytes = kMaxDatagramBytes;
};

enum class ByteSourceKind : std::uint8_t { kStandardInput, kFile, kDevice, kUdp };

/// What one Read brought.
enum class ReadEvent : std::uint8_t {
  kData,          ///< `bytes` bytes were read
  kIdle,          ///< nothing within the timeout (or waiting to reconnect)
  kDisconnected,  ///< the device went away (partial frames or lines must be dropped)
  kReconnected,   ///< the device is back; reading continues
  kEnd,           ///< end of a file or of standard input
};

struct ReadResult {
  ReadEvent event = ReadEvent::kIdle;
  std::size_t bytes = 0;
};

struct ByteSourceCounters {
  std::uint64_t bytes = 0;
  std::uint64_t datagrams = 0;           ///< UDP only: datagrams whose bytes were read
  std::uint64_t empty_datagrams = 0;     ///< UDP only: zero-length datagrams (ignored)
  std::uint64_t oversize_datagrams = 0;  ///< UDP only: datagrams over max_datagram_bytes (dropped whole)
  std::uint64_t oversize_bytes = 0;      ///< UDP only: the bytes of those datagrams (not in `bytes`)
  std::uint64_t connects = 0;            ///< successful opens (1 for a file or stdin)
  std::uint64_t disconnects = 0;
  std::uint64_t reopen_attempts = 0;  ///< failed attempts while the device was away
};

class ByteSource {
 public:
  /// Opens the source; throws ByteSourceError naming it (missing file, not a serial port, bad baud
  /// rate, port in use, ...). A device that exists but cannot be opened yet is an error here: the
  /// service starts only on a working link and reconnects after that.
  explicit ByteSource(ByteSourceConfig config);
  ~ByteSource();
  ByteSource(const ByteSource&) = delete;
  ByteSource& operator=(const ByteSource&) = delete;

  /// Waits at most `timeout` for bytes and reads what is there into `buffer`. A UDP source reads
  /// one datagram per call (at most min(buffer size, max_datagram_bytes) bytes) and never ends.
  ReadResult Read(std::span<std::uint8_t> buffer, std::chrono::milliseconds timeout);

  [[nodiscard]] ByteSourceKind kind() const { return kind_; }
  /// The name used in messages ("<stdin>", the path, "udp:127.0.0.1:9000").
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] const ByteSourceCounters& counters() const { return counters_; }
  [[nodiscard]] bool connected() const { return fd_ >= 0; }

 private:
  void OpenDevice();
  void CloseFd();

  ByteSourceConfig config_;
  ByteSourceKind kind_ = ByteSourceKind::kStandardInput;
  std::string name_;
  int fd_ = -1;
  bool owns_fd_ = false;
  std::chrono::steady_clock::time_point next_attempt_{};
  ByteSourceCounters counters_;
};

/// The termios speed constant for a baud rate; throws ByteSourceError for a rate termios lacks.
unsigned BaudConstant(int baud);

}  // namespace underfoot::io
