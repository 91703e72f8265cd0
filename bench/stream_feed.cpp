// underfoot_stream_feed: a live foot-force sample stream for soak tests of `underfoot stream`
// (bench/stream_soak.py). It simulates one walk over all five surfaces with the project's simulator
// (SimulateFootForceRecording: each surface's two walks, surface after surface), then replays it
// cyclically until --samples rows have been written, as text lines ("left,right\n", or
// "seq,left,right\n" with --seq) or as binary frames of core/sample_frames.hpp (EncodeSampleFrame,
// channels = 2, the sequence number counting rows). Output goes out in large chunks straight to the
// file descriptor, optionally paced to --rate rows per second.
//
// At the end it reports the exact per-channel count, sum and sum of squares of the rows whose bytes
// were completely written (integers, as decimal strings), as one JSON object on stderr or in --sums
// FILE, so that a consumer can compute the exact mean and population variance of what it was sent.
//
//   underfoot_stream_feed [--samples N] [--framing text|binary] [--seq] [--rows-per-frame R]
//                         [--rate HZ] [-o PATH] [--sums FILE] [--seed S] [--seq-start S] [-q]
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/sample_frames.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace {

namespace core = underfoot::core;
namespace pl = underfoot::pipelines;

// __extension__: unsigned __int128 is a GCC/Clang extension (-Wpedantic).
__extension__ typedef unsigned __int128 Uint128;

constexpr std::size_t kChannels = 2;
constexpr std::size_t kMaxRowsPerFrame = core::kMaxFramePayload / (2 * kChannels);
constexpr std::size_t kChunkBytes = std::size_t{1} << 20;
// The longest text line: "4294967295,1023,1023\n".
constexpr std::size_t kMaxLineBytes = 21;

volatile std::sig_atomic_t g_stop = 0;

/// SIGINT / SIGTERM: stop after the chunk being written.
extern "C" void OnStopSignal(int) { g_stop = 1; }

/// Decimal digits of an unsigned 128-bit integer.
std::string ToDecimal(Uint128 v) {
  if (v == 0) return "0";
  std::string s;
  while (v != 0) {
    s.insert(s.begin(), static_cast<char>('0' + static_cast<int>(v % 10)));
    v /= 10;
  }
  return s;
}

/// Parses a non-negative integer count written as digits or in scientific notation ("1e8",
/// "2.5e6"); the value must be an exact integer below 2^63. Throws std::invalid_argument otherwise.
std::uint64_t ParseCount(const std::string& text) {
  const auto bad = [&text](const char* why) { return std::invalid_argument(fmt::format("'{}': {}", text, why)); };
  std::size_t i = 0;
  Uint128 mantissa = 0;
  int exponent = 0;
  bool digits = false;
  const auto take_digit = [&](char c) {
    mantissa = mantissa * 10 + static_cast<unsigned>(c - '0');
    if (mantissa > (Uint128{1} << 63)) throw bad("too large");
    digits = true;
  };
  for (; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) take_digit(text[i]);
  if (i < text.size() && text[i] == '.') {
    for (++i; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) {
      take_digit(text[i]);
      --exponent;
    }
  }
  if (!digits) throw bad("not a number");
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    bool negative = false;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) negative = text[i++] == '-';
    int e = 0;
    bool exp_digits = false;
    for (; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) {
      e = e * 10 + (text[i] - '0');
      if (e > 40) throw bad("exponent too large");
      exp_digits = true;
    }
    if (!exp_digits) throw bad("exponent without digits");
    exponent += negative ? -e : e;
  }
  if (i != text.size()) throw bad("trailing characters");
  for (; exponent < 0; ++exponent) {
    if (mantissa % 10 != 0) throw bad("not an integer");
    mantissa /= 10;
  }
  for (; exponent > 0; --exponent) {
    mantissa *= 10;
    if (mantissa >= (Uint128{1} << 63)) throw bad("too large");
  }
  if (mantissa >= (Uint128{1} << 63)) throw bad("too large");
  return static_cast<std::uint64_t>(mantissa);
}

/// Exact running sums of one channel's integer samples.
struct ChannelSums {
  std::uint64_t count = 0;
  Uint128 sum = 0;
  Uint128 sum_squares = 0;
};

/// The simulated walk, replayed cyclically: `rows` rows of (left, right) ADC counts, interleaved.
struct Walk {
  std::vector<std::int16_t> values;
  std::size_t rows = 0;
  std::size_t trials = 0;
};

/// Simulates every surface's two walks (the recording `underfoot simulate foot_force` writes, with
/// this seed) and concatenates them in recording order.
Walk SimulateWalk(std::uint64_t seed) {
  pl::SimulatedWalkPlan plan;
  plan.sim.seed = seed;
  const auto rec = pl::SimulateFootForceRecording(plan);
  Walk w;
  for (const auto& trial : rec.trials) {
    for (const auto& row : trial.rows) {
      w.values.push_back(static_cast<std::int16_t>(row.left));
      w.values.push_back(static_cast<std::int16_t>(row.right));
    }
  }
  w.rows = w.values.size() / kChannels;
  w.trials = rec.trials.size();
  if (w.rows == 0) throw std::runtime_error("the simulated walk is empty");
  return w;
}

/// Adds rows [pos, pos + rows) of the cyclic walk to the channel sums.
void AccumulateRows(const Walk& walk, std::size_t pos, std::uint64_t rows, std::array<ChannelSums, kChannels>& sums) {
  // One call covers at most one chunk (< 3e5 rows): q stays far below 2^64.
  std::array<std::uint64_t, kChannels> s{}, q{};
  const std::uint64_t n = rows;
  while (rows > 0) {
    const std::size_t run = static_cast<std::size_t>(std::min<std::uint64_t>(rows, walk.rows - pos));
    const std::int16_t* v = walk.values.data() + kChannels * pos;
    for (std::size_t r = 0; r < run; ++r) {
      for (std::size_t c = 0; c < kChannels; ++c) {
        const auto x = static_cast<std::uint64_t>(static_cast<std::uint16_t>(v[kChannels * r + c]));
        s[c] += x;
        q[c] += x * x;
      }
    }
    rows -= run;
    pos = 0;
  }
  for (std::size_t c = 0; c < kChannels; ++c) {
    sums[c].count += n;
    sums[c].sum += s[c];
    sums[c].sum_squares += q[c];
  }
}

/// Digits of 0..1023 for the text lines, precomputed.
class CountDigits {
 public:
  CountDigits() {
    for (std::size_t v = 0; v < table_.size(); ++v) {
      const auto r = std::to_chars(table_[v].data(), table_[v].data() + 4, v);
      length_[v] = static_cast<std::uint8_t>(r.ptr - table_[v].data());
    }
  }
  /// Writes the decimal digits of v (0..1023) at p; returns the end.
  std::uint8_t* Put(std::uint8_t* p, std::uint16_t v) const {
    std::memcpy(p, table_[v].data(), 4);
    return p + length_[v];
  }

 private:
  std::array<std::array<char, 4>, 1024> table_{};
  std::array<std::uint8_t, 1024> length_{};
};

/// The command line.
struct Options {
  std::string samples_text = "1e8";
  std::string framing = "text";
  bool seq = false;
  std::size_t rows_per_frame = 8;
  double rate_hz = 0.0;
  std::string out = "-";
  std::string sums_path;
  std::uint64_t seed = 2;
  std::uint32_t seq_start = 0;
  bool quiet = false;
};

/// Opens the output: stdout for "-", a character device or FIFO as it is (a terminal is switched
/// to raw mode so that no byte is translated), anything else created or truncated.
int OpenOutput(const std::string& path) {
  if (path == "-") return STDOUT_FILENO;
  struct stat st {};
  const bool special = ::stat(path.c_str(), &st) == 0 && (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode));
  const int fd = special ? ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC)
                         : ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("{}: cannot open for writing: {}", path, std::strerror(errno)));
  if (::isatty(fd)) {
    termios t{};
    if (::tcgetattr(fd, &t) == 0) {
      ::cfmakeraw(&t);
      if (::tcsetattr(fd, TCSANOW, &t) != 0) {
        throw std::runtime_error(fmt::format("{}: cannot set raw mode: {}", path, std::strerror(errno)));
      }
    }
  }
  return fd;
}

/// Why the feed ended.
enum class StopReason { kDone, kSignal, kBrokenPipe, kWriteError };

/// The name of a stop reason in the sums JSON.
const char* StopName(StopReason r) {
  switch (r) {
    case StopReason::kDone:
      return "done";
    case StopReason::kSignal:
      return "signal";
    case StopReason::kBrokenPipe:
      return "broken_pipe";
    case StopReason::kWriteError:
      return "write_error";
  }
  return "?";
}

/// Writes all of `bytes` to fd; returns how many were written before an error or a stop signal.
std::size_t WriteAll(int fd, std::span<const std::uint8_t> bytes, StopReason& reason, int& error) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) {
      if (g_stop) {
        reason = StopReason::kSignal;
        return done;
      }
      continue;
    }
    error = n < 0 ? errno : EIO;
    reason = error == EPIPE ? StopReason::kBrokenPipe : StopReason::kWriteError;
    return done;
  }
  return done;
}

/// Sleeps until `deadline` (steady clock) or a stop signal.
void SleepUntil(std::chrono::steady_clock::time_point deadline) {
  while (!g_stop) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - now).count();
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(ns / 1000000000);
    ts.tv_nsec = static_cast<long>(ns % 1000000000);
    ::nanosleep(&ts, nullptr);
  }
}

/// Simulates the walk, writes the stream and reports the sums; returns the exit status.
int Run(const Options& o) {
  const std::uint64_t total = ParseCount(o.samples_text);  // 0 = endless
  const bool binary = o.framing == "binary";
  if (binary && o.seq) throw std::invalid_argument("--seq is for --framing text (binary frames always carry one)");
  if (binary && (o.rows_per_frame < 1 || o.rows_per_frame > kMaxRowsPerFrame)) {
    throw std::invalid_argument(fmt::format("--rows-per-frame must be 1..{}", kMaxRowsPerFrame));
  }
  if (!(o.rate_hz >= 0.0)) throw std::invalid_argument("--rate must be >= 0");

  const Walk walk = SimulateWalk(o.seed);
  const int fd = OpenOutput(o.out);
  std::signal(SIGPIPE, SIG_IGN);
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;  // no SA_RESTART: a blocked write returns EINTR
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  const std::size_t unit_rows = binary ? o.rows_per_frame : 1;
  const std::size_t unit_bytes_max =
      binary ? core::kFrameHeaderBytes + 2 * kChannels * unit_rows + core::kFrameCrcBytes : kMaxLineBytes;
  const std::size_t chunk_units = kChunkBytes / unit_bytes_max;
  std::vector<std::uint8_t> buffer(chunk_units * unit_bytes_max);
  // Bytes end of every unit in the chunk, to account for a chunk that was written only in part.
  std::vector<std::size_t> unit_end(chunk_units);
  std::vector<std::uint32_t> unit_rows_of(chunk_units);
  std::array<std::int16_t, kMaxRowsPerFrame * kChannels> wrap_rows{};
  const CountDigits digits;

  std::array<ChannelSums, kChannels> sums{};
  std::uint64_t written_rows = 0, written_units = 0, written_bytes = 0;
  std::size_t pos = 0;  // row of the walk written next
  std::uint32_t seq = o.seq_start;
  StopReason reason = StopReason::kDone;
  int error = 0;
  const auto t0 = std::chrono::steady_clock::now();

  while (!g_stop && (total == 0 || written_rows < total)) {
    const std::uint64_t remaining = total == 0 ? UINT64_MAX : total - written_rows;
    std::uint64_t rows_now = std::min<std::uint64_t>(remaining, std::uint64_t{chunk_units} * unit_rows);
    if (o.rate_hz > 0.0) {
      // Rows due by now (the first at t0), in whole units except for the final one.
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const auto due = static_cast<std::uint64_t>(elapsed * o.rate_hz) + 1;
      std::uint64_t ready = due > written_rows ? due - written_rows : 0;
      if (ready < remaining) ready -= ready % unit_rows;
      rows_now = std::min(rows_now, ready);
      if (rows_now == 0) {
        const std::uint64_t next_unit_end = written_rows + std::min<std::uint64_t>(unit_rows, remaining);
        SleepUntil(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(static_cast<double>(next_unit_end - 1) / o.rate_hz)));
        continue;
      }
    }

    // Encode the chunk.
    const std::size_t chunk_pos = pos;
    std::size_t bytes = 0, units = 0;
    std::uint64_t left = rows_now;
    while (left > 0) {
      const auto rows = static_cast<std::size_t>(std::min<std::uint64_t>(left, unit_rows));
      if (binary) {
        std::span<const std::int16_t> samples;
        if (pos + rows <= walk.rows) {
          samples = std::span<const std::int16_t>(walk.values.data() + kChannels * pos, kChannels * rows);
        } else {
          for (std::size_t r = 0; r < rows; ++r) {
            const std::size_t p = (pos + r) % walk.rows;
            for (std::size_t c = 0; c < kChannels; ++c) wrap_rows[kChannels * r + c] = walk.values[kChannels * p + c];
          }
          samples = std::span<const std::int16_t>(wrap_rows.data(), kChannels * rows);
        }
        const std::size_t n =
            core::EncodeSampleFrame(seq, kChannels, samples, std::span<std::uint8_t>(buffer).subspan(bytes));
        if (n == 0) throw std::logic_error("EncodeSampleFrame refused a frame");
        bytes += n;
      } else {
        std::uint8_t* p = buffer.data() + bytes;
        if (o.seq) {
          const auto r = std::to_chars(reinterpret_cast<char*>(p), reinterpret_cast<char*>(p) + 10, seq);
          p = reinterpret_cast<std::uint8_t*>(r.ptr);
          *p++ = ',';
        }
        p = digits.Put(p, static_cast<std::uint16_t>(walk.values[kChannels * pos]));
        *p++ = ',';
        p = digits.Put(p, static_cast<std::uint16_t>(walk.values[kChannels * pos + 1]));
        *p++ = '\n';
        bytes = static_cast<std::size_t>(p - buffer.data());
      }
      seq += static_cast<std::uint32_t>(rows);  // counts rows, wraps like the frame field
      pos = (pos + rows) % walk.rows;
      unit_end[units] = bytes;
      unit_rows_of[units] = static_cast<std::uint32_t>(rows);
      ++units;
      left -= rows;
    }

    const std::size_t sent = WriteAll(fd, std::span<const std::uint8_t>(buffer.data(), bytes), reason, error);
    std::uint64_t rows_sent = rows_now, units_sent = units;
    if (sent < bytes) {
      // Only units whose bytes all went out count.
      rows_sent = 0;
      units_sent = 0;
      while (units_sent < units && unit_end[units_sent] <= sent) rows_sent += unit_rows_of[units_sent++];
    }
    AccumulateRows(walk, chunk_pos, rows_sent, sums);
    written_rows += rows_sent;
    written_units += units_sent;
    written_bytes += sent;
    if (sent < bytes) break;
  }
  if (g_stop && reason == StopReason::kDone) reason = StopReason::kSignal;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (fd != STDOUT_FILENO) ::close(fd);

  const bool complete = total != 0 && written_rows == total;
  std::string j = fmt::format(
      "{{\"type\":\"feed_sums\",\"framing\":\"{}\",\"seq\":{},\"rows_per_frame\":{},\"rate_hz\":{},\"seed\":{},"
      "\"seq_start\":{},\"samples_requested\":{},\"samples\":{},\"complete\":{},\"stopped\":\"{}\",\"error\":\"{}\","
      "\"bytes\":{},\"{}\":{},\"walk_samples\":{},\"walk_trials\":{},\"walk_cycles\":{:.6f},\"wall_s\":{:.6f},"
      "\"samples_per_s\":{:.1f},\"channels\":[",
      o.framing, (binary || o.seq) ? "true" : "false", binary ? o.rows_per_frame : 1, o.rate_hz, o.seed, o.seq_start,
      total, written_rows, complete ? "true" : "false", StopName(reason), error ? std::strerror(error) : "",
      written_bytes, binary ? "frames" : "lines", written_units, walk.rows, walk.trials,
      static_cast<double>(written_rows) / static_cast<double>(walk.rows), wall,
      wall > 0 ? static_cast<double>(written_rows) / wall : 0.0);
  constexpr std::array<const char*, kChannels> kNames = {"left", "right"};
  for (std::size_t c = 0; c < kChannels; ++c) {
    j += fmt::format("{}{{\"name\":\"{}\",\"count\":{},\"sum\":\"{}\",\"sum_squares\":\"{}\"}}", c ? "," : "",
                     kNames[c], sums[c].count, ToDecimal(sums[c].sum), ToDecimal(sums[c].sum_squares));
  }
  j += "]}\n";
  if (o.sums_path.empty()) {
    std::fputs(j.c_str(), stderr);
  } else {
    std::FILE* f = std::fopen(o.sums_path.c_str(), "w");
    if (f == nullptr || std::fputs(j.c_str(), f) < 0 || std::fclose(f) != 0) {
      throw std::runtime_error(o.sums_path + ": cannot write the sums");
    }
    if (!o.quiet) {
      std::fprintf(stderr, "stream_feed: %llu samples (%s), %llu bytes in %.3f s (%.3g samples/s), stopped: %s\n",
                   static_cast<unsigned long long>(written_rows), o.framing.c_str(),
                   static_cast<unsigned long long>(written_bytes), wall,
                   wall > 0 ? static_cast<double>(written_rows) / wall : 0.0, StopName(reason));
    }
  }
  if (reason == StopReason::kWriteError) return 1;
  if (total != 0 && !complete) return reason == StopReason::kSignal ? 130 : 1;
  return 0;
}

}  // namespace

/// Command line: see the top of this file and --help.
int main(int argc, char** argv) {
  try {
    Options o;
    CLI::App app{
        "An endless simulated foot-force walk as a live sample stream (text lines or binary frames), with the "
        "exact sums of what was written"};
    app.add_option("--samples", o.samples_text,
                   "Rows (samples of both feet) to write; 1e8 syntax accepted; 0 = endless")
        ->capture_default_str();
    app.add_option("--framing", o.framing, "text: 'left,right' lines; binary: frames of core/sample_frames.hpp")
        ->check(CLI::IsMember({"text", "binary"}))
        ->capture_default_str();
    app.add_flag("--seq", o.seq, "text: 'seq,left,right' lines (seq counts rows from --seq-start, wraps at 2^32)");
    app.add_option("--rows-per-frame", o.rows_per_frame, "binary: rows per frame (1..60)")->capture_default_str();
    app.add_option("--rate", o.rate_hz, "Rows per second (0 = as fast as possible)")->capture_default_str();
    app.add_option("-o,--out", o.out, "Output: '-' (stdout), a file, a FIFO or a device")->capture_default_str();
    app.add_option("--sums", o.sums_path, "Write the exact sums as JSON to this file (default: on stderr)");
    app.add_option("--seed", o.seed, "Simulator seed of the walk")->capture_default_str();
    app.add_option("--seq-start", o.seq_start, "Sequence number of the first row")->capture_default_str();
    app.add_flag("-q,--quiet", o.quiet, "No summary line on stderr when --sums is given");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e);
    }
    return Run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stream_feed: %s\n", e.what());
    return 2;
  }
}
