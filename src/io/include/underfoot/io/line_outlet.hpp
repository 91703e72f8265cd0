#pragma once
/// Where a live stream's JSON lines go (docs/stream.md, "Outputs"): standard output and/or a Unix
/// stream socket that any number of local clients (up to `max_clients`) connect to. Every client
/// gets every line written after it connected; a client that does not keep up (its socket buffer
/// full) loses lines, which are counted, rather than stalling recognition; a client that hangs up
/// is dropped. Every write to standard output is checked: the first one that fails stops standard
/// output for good, and the caller learns why (`stdout_error()`).
#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::io {

class LineOutletError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct LineOutletConfig {
  bool to_stdout = true;
  /// Path of the listening Unix socket, "" for none. A socket file there that a live process
  /// serves (a test connect succeeds) is refused; a stale one (the connect is refused) is replaced;
  /// any other existing file is an error. At exit the socket file is removed only if it is still
  /// the one this outlet created (same device and inode).
  std::string unix_socket;
  /// Clients served at once; a further one is accepted and closed at once (`clients_refused`), so
  /// that local clients cannot exhaust the process's file descriptors.
  std::size_t max_clients = 64;
  /// When set, a write to standard output interrupted by a signal while this flag is true gives
  /// up (the service is shutting down) instead of retrying.
  const std::atomic<bool>* stop = nullptr;
};

struct LineOutletCounters {
  std::uint64_t lines = 0;                     ///< lines published
  std::uint64_t stdout_lines_written = 0;      ///< lines written whole to standard output
  std::uint64_t stdout_lines_undelivered = 0;  ///< lines standard output did not get (failed, or after a failure)
  std::uint64_t clients_accepted = 0;
  std::uint64_t clients_refused = 0;       ///< over max_clients: closed at once
  std::uint64_t clients_lost = 0;          ///< hung up, or write error
  std::uint64_t client_lines_dropped = 0;  ///< lines a slow client did not get
};

class LineOutlet {
 public:
  /// Throws LineOutletError naming the socket path (too long, in use by a live process, not a
  /// socket, cannot bind or listen).
  explicit LineOutlet(LineOutletConfig config);
  ~LineOutlet();
  LineOutlet(const LineOutlet&) = delete;
  LineOutlet& operator=(const LineOutlet&) = delete;

  /// Accepts clients that are waiting to connect (never blocks).
  void Poll();
  /// Writes one line (it must end in '\n') to standard output and to every client. Returns false
  /// once a write to standard output has failed (then `stdout_error()` says why; EPIPE: the
  /// reader, such as `head`, went away); clients still get the line.
  bool Publish(std::string_view line);

  [[nodiscard]] const LineOutletCounters& counters() const { return counters_; }
  [[nodiscard]] std::size_t clients() const { return clients_.size(); }
  /// errno of the write to standard output that failed (0: none failed). EINTR: given up because
  /// the service was stopping.
  [[nodiscard]] int stdout_error() const { return stdout_error_; }

 private:
  bool WriteStdout(std::string_view line);

  LineOutletConfig config_;
  int listen_fd_ = -1;
  dev_t socket_dev_ = 0;  // the socket file this outlet created
  ino_t socket_ino_ = 0;
  std::vector<int> clients_;
  int stdout_error_ = 0;
  LineOutletCounters counters_;
};

}  // namespace underfoot::io
