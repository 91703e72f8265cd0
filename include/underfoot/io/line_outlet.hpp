#pragma once
/// Where a live stream's JSON lines go (docs/stream.md, "Outputs"): standard output and/or a Unix
/// stream socket that any number of local clients connect to. Every client gets every line written
/// after it connected; a client that does not keep up (its socket buffer full) loses lines, which
/// are counted, rather than stalling recognition; a client that hangs up is dropped.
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
  /// Path of the listening Unix socket, "" for none. A stale socket file there is replaced; any
  /// other existing file is an error. The socket file is removed at exit.
  std::string unix_socket;
};

struct LineOutletCounters {
  std::uint64_t lines = 0;
  std::uint64_t clients_accepted = 0;
  std::uint64_t clients_lost = 0;         ///< hung up, or write error
  std::uint64_t client_lines_dropped = 0; ///< lines a slow client did not get
};

class LineOutlet {
 public:
  explicit LineOutlet(LineOutletConfig config);
  ~LineOutlet();
  LineOutlet(const LineOutlet&) = delete;
  LineOutlet& operator=(const LineOutlet&) = delete;

  /// Accepts clients that are waiting to connect (never blocks).
  void Poll();
  /// Writes one line (it must end in '\n') to standard output and to every client.
  /// Returns false once standard output is closed (a reader such as `head` went away).
  bool Publish(std::string_view line);

  [[nodiscard]] const LineOutletCounters& counters() const { return counters_; }
  [[nodiscard]] std::size_t clients() const { return clients_.size(); }

 private:
  LineOutletConfig config_;
  int listen_fd_ = -1;
  std::vector<int> clients_;
  bool stdout_ok_ = true;
  LineOutletCounters counters_;
};

}  // namespace underfoot::io
