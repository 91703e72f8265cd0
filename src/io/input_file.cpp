// Bounded input reading (src/io/include/underfoot/io/input_file.hpp, docs/formats.md "Bounds").
#include "underfoot/io/input_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <new>
#include <system_error>

namespace underfoot::io {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kChunk = 64 * 1024;

std::string ErrnoText(int error) { return std::error_code(error, std::generic_category()).message(); }

std::string Size(std::uint64_t bytes) {
  if (bytes >= kInputMiB && bytes % kInputMiB == 0) return fmt::format("{} MiB", bytes / kInputMiB);
  if (bytes >= kInputKiB && bytes % kInputKiB == 0) return fmt::format("{} KiB", bytes / kInputKiB);
  return fmt::format("{} bytes", bytes);
}

std::string Where(const InputLimits& limits) {
  return fmt::format("the bound for {} (a fixed bound, docs/formats.md \"Bounds\")", limits.kind);
}

[[noreturn]] void TooLarge(const fs::path& path, std::uint64_t size, bool exact, const InputLimits& limits) {
  if (exact) {
    throw InputFileError(fmt::format("{}: the file has {} bytes, more than {}, {}", path.string(), size,
                                     Size(limits.max_bytes), Where(limits)));
  }
  throw InputFileError(fmt::format("{}: more than {} read, {}; is it the file you meant?", path.string(),
                                   Size(limits.max_bytes), Where(limits)));
}

[[noreturn]] void LineTooLong(const fs::path& path, std::size_t line, const InputLimits& limits) {
  throw InputFileError(fmt::format("{}:{}: a line longer than {} without a line end, {}; is it a text file?",
                                   path.string(), line, Size(limits.max_line_bytes), Where(limits)));
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  [[nodiscard]] int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

// Opens for reading and checks a regular file's size. Returns the fd; `size` is the regular file's
// size (0 for anything else).
int OpenInput(const fs::path& path, const InputLimits* limits, std::uint64_t& size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw InputFileError(fmt::format("{}: cannot open: {}", path.string(), ErrnoText(errno)));
  Fd guard(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputFileError(fmt::format("{}: cannot read: {}", path.string(), ErrnoText(errno)));
  if (S_ISDIR(st.st_mode)) throw InputFileError(fmt::format("{}: cannot read: {}", path.string(), ErrnoText(EISDIR)));
  size = 0;
  if (S_ISREG(st.st_mode)) {
    size = static_cast<std::uint64_t>(st.st_size);
    if (limits != nullptr && size > limits->max_bytes) TooLarge(path, size, true, *limits);
  }
  return guard.release();
}

// One read(); 0 at the end. Throws with errno's text.
std::size_t ReadSome(int fd, const fs::path& path, char* into, std::size_t n) {
  for (;;) {
    const ssize_t got = ::read(fd, into, n);
    if (got >= 0) return static_cast<std::size_t>(got);
    if (errno == EINTR) continue;
    throw InputFileError(fmt::format("{}: cannot read: {}", path.string(), ErrnoText(errno)));
  }
}

}  // namespace

std::string ReadInputFile(const fs::path& path, const InputLimits& limits) {
  std::uint64_t size = 0;
  const Fd fd(OpenInput(path, &limits, size));
  std::string text;
  const auto no_memory = [&](std::uint64_t bytes) {
    return InputFileError(fmt::format("{}: not enough memory to read {} bytes (within {}, {})", path.string(), bytes,
                                      Size(limits.max_bytes), Where(limits)));
  };
  try {
    if (size > 0) text.reserve(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    throw no_memory(size);
  }
  std::size_t line = 1;
  std::size_t line_bytes = 0;  // of the line being read, so far
  std::string chunk(kChunk, '\0');
  for (;;) {
    const std::size_t got = ReadSome(fd.get(), path, chunk.data(), chunk.size());
    if (got == 0) break;
    if (text.size() + got > limits.max_bytes) TooLarge(path, text.size() + got, false, limits);
    // The line bound, chunk by chunk: refused as soon as a line passes it.
    std::size_t at = 0;
    while (at < got) {
      const void* nl = std::memchr(chunk.data() + at, '\n', got - at);
      const std::size_t end =
          nl == nullptr ? got : static_cast<std::size_t>(static_cast<const char*>(nl) - chunk.data());
      line_bytes += end - at;
      if (line_bytes > limits.max_line_bytes) LineTooLong(path, line, limits);
      if (nl == nullptr) break;
      ++line;
      line_bytes = 0;
      at = end + 1;
    }
    try {
      text.append(chunk.data(), got);
    } catch (const std::bad_alloc&) {
      throw no_memory(text.size() + got);
    }
  }
  return text;
}

std::string ReadInputHead(const fs::path& path, std::size_t max_bytes) {
  std::uint64_t size = 0;
  const Fd fd(OpenInput(path, nullptr, size));
  std::string head(max_bytes, '\0');
  std::size_t have = 0;
  while (have < max_bytes) {
    const std::size_t got = ReadSome(fd.get(), path, head.data() + have, max_bytes - have);
    if (got == 0) break;
    const void* nl = std::memchr(head.data() + have, '\n', got);
    have += got;
    if (nl != nullptr) {
      have = static_cast<std::size_t>(static_cast<const char*>(nl) - head.data()) + 1;
      break;
    }
  }
  head.resize(have);
  return head;
}

InputLineReader::InputLineReader(fs::path path, const InputLimits& limits) : path_(std::move(path)), limits_(limits) {
  std::uint64_t size = 0;
  fd_ = OpenInput(path_, &limits_, size);
}

InputLineReader::~InputLineReader() {
  if (fd_ >= 0) ::close(fd_);
}

bool InputLineReader::Fill() {
  if (eof_) return false;
  if (pos_ > 0) {  // keep only the unread part
    buffer_.erase(0, pos_);
    pos_ = 0;
  }
  const std::size_t old = buffer_.size();
  buffer_.resize(old + kChunk);
  const std::size_t got = ReadSome(fd_, path_, buffer_.data() + old, kChunk);
  buffer_.resize(old + got);
  if (got == 0) {
    eof_ = true;
    return false;
  }
  total_ += got;
  if (total_ > limits_.max_bytes) TooLarge(path_, total_, false, limits_);
  return true;
}

bool InputLineReader::Next(std::string& line) {
  std::size_t searched = pos_;  // bytes before this are known to hold no '\n'
  for (;;) {
    const void* nl = std::memchr(buffer_.data() + searched, '\n', buffer_.size() - searched);
    if (nl != nullptr) {
      const auto end = static_cast<std::size_t>(static_cast<const char*>(nl) - buffer_.data());
      if (end - pos_ > limits_.max_line_bytes) LineTooLong(path_, line_ + 1, limits_);
      line.assign(buffer_, pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      return true;
    }
    if (buffer_.size() - pos_ > limits_.max_line_bytes) LineTooLong(path_, line_ + 1, limits_);
    const std::size_t unread = buffer_.size() - pos_;
    if (!Fill()) break;
    searched = pos_ + unread;  // Fill moved the unread part to the front
  }
  if (pos_ == buffer_.size()) return false;
  line.assign(buffer_, pos_, buffer_.size() - pos_);
  pos_ = buffer_.size();
  ++line_;
  return true;
}

}  // namespace underfoot::io
