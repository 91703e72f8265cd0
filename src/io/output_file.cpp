#include "underfoot/io/output_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <random>
#include <streambuf>
#include <system_error>

namespace underfoot::io {
namespace {

namespace fs = std::filesystem;

std::string ErrnoText(int error) { return std::error_code(error, std::generic_category()).message(); }

// A test hook (tests/cli/atomic_write_test.sh): UNDERFOOT_TEST_KILL_AT_WRITE_STEP=N kills the
// process with SIGKILL at the N-th step of writing outputs (1 temporary file created, 2 half the
// bytes written, 3 all bytes written, 4 fsynced, 5 renamed, 6 folder fsynced; then 7.. for the
// next output), so the test can look at what a power cut at that moment leaves.
void MaybeKillAtStep() {
  static const long kill_at = [] {
    const char* v = std::getenv("UNDERFOOT_TEST_KILL_AT_WRITE_STEP");
    return v == nullptr ? 0L : std::strtol(v, nullptr, 10);
  }();
  static long step = 0;
  if (kill_at <= 0) return;
  if (++step == kill_at) ::raise(SIGKILL);
}

std::string RandomSuffix() {
  static std::mt19937_64 rng{std::random_device{}() ^
                             static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
                             (static_cast<std::uint64_t>(::getpid()) << 32)};
  return fmt::format("{:016x}", rng());
}

bool WriteAll(int fd, const char* data, std::size_t size, int& error) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno;
      return false;
    }
    if (n == 0) {
      error = EIO;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

// An ostream buffer over the temporary file's descriptor: 64 KiB buffered, the first error kept.
class AtomicOutputFile::Buffer : public std::streambuf {
 public:
  explicit Buffer(int fd) : fd_(fd), data_(1 << 16) { setp(data_.data(), data_.data() + data_.size()); }
  int error() const { return error_; }
  bool FlushAll() { return sync() == 0; }

 protected:
  int_type overflow(int_type ch) override {
    if (sync() != 0) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  int sync() override {
    if (error_ != 0) return -1;
    const auto n = static_cast<std::size_t>(pptr() - pbase());
    if (n > 0 && !WriteAll(fd_, pbase(), n, error_)) return -1;
    setp(data_.data(), data_.data() + data_.size());
    return 0;
  }

 private:
  int fd_;
  std::vector<char> data_;
  int error_ = 0;
};

AtomicOutputFile::AtomicOutputFile(fs::path target) : target_(std::move(target)) {
  if (target_.empty()) throw OutputFileError("an output file name is empty");
  const fs::path folder = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::is_directory(target_, ec))
    throw OutputFileError(fmt::format("{}: is a folder, not a file to write", target_.string()));
  mode_t mode = 0666;
  struct stat existing {};
  const bool had_target = ::stat(target_.c_str(), &existing) == 0;
  if (had_target && (S_ISCHR(existing.st_mode) || S_ISFIFO(existing.st_mode))) {
    // A device or a pipe (/dev/stdout, /dev/null, a FIFO): there is no file to replace, so the bytes
    // go straight to it, every write still checked (`--json /dev/full` fails with a message).
    fd_ = ::open(target_.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd_ < 0) {
      const int error = errno;
      throw OutputFileError(fmt::format("{}: cannot open for writing: {}", target_.string(), ErrnoText(error)));
    }
    direct_ = true;
    buffer_ = std::make_unique<Buffer>(fd_);
    stream_ = std::make_unique<std::ostream>(buffer_.get());
    return;
  }
  if (had_target) {
    if (!S_ISREG(existing.st_mode))
      throw OutputFileError(fmt::format(
          "{}: exists and is neither a regular file nor a device or pipe; refusing to replace it", target_.string()));
    mode = existing.st_mode & 07777;
  }
  for (int attempt = 0; attempt < 16 && fd_ < 0; ++attempt) {
    temp_ = folder / fmt::format(".{}.tmp-{}", target_.filename().string(), RandomSuffix());
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
    if (fd_ < 0 && errno != EEXIST) break;
  }
  if (fd_ < 0) {
    const int error = errno;
    throw OutputFileError(fmt::format("{}: cannot create a temporary file in {}: {}", target_.string(), folder.string(),
                                      ErrnoText(error)));
  }
  // open() applies the umask to a new file; an existing target's bits are kept exactly.
  if (had_target) (void)::fchmod(fd_, mode);
  MaybeKillAtStep();
  buffer_ = std::make_unique<Buffer>(fd_);
  stream_ = std::make_unique<std::ostream>(buffer_.get());
}

AtomicOutputFile::~AtomicOutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicOutputFile::Fail(const std::string& what, int error) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_.empty()) ::unlink(temp_.c_str());
  temp_.clear();
  const std::string why = error == ENOSPC  ? "no space left on the device"
                          : error == EFBIG ? "file too large (a file-size limit, ulimit -f?)"
                                           : ErrnoText(error);
  if (direct_) throw OutputFileError(fmt::format("{}: {} failed: {}", target_.string(), what, why));
  std::error_code ec;
  throw OutputFileError(fmt::format("{}: {} failed: {}; the file was not written{}", target_.string(), what, why,
                                    fs::exists(target_, ec) ? " (its previous content is kept)" : ""));
}

void AtomicOutputFile::Write(std::string_view bytes) {
  if (committed_ || fd_ < 0)
    throw OutputFileError(fmt::format("{}: write after the file was closed", target_.string()));
  stream_->write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!*stream_) Fail("writing", buffer_->error() != 0 ? buffer_->error() : EIO);
}

std::ostream& AtomicOutputFile::stream() { return *stream_; }

void AtomicOutputFile::Commit() {
  if (committed_ || fd_ < 0) throw OutputFileError(fmt::format("{}: committed twice", target_.string()));
  stream_->flush();
  if (!*stream_ || !buffer_->FlushAll()) Fail("writing", buffer_->error() != 0 ? buffer_->error() : EIO);
  if (direct_) {
    const int result = ::close(fd_);
    fd_ = -1;
    committed_ = true;
    if (result != 0 && errno != EINTR) Fail("closing", errno);
    return;
  }
  MaybeKillAtStep();  // all bytes written
  if (::fsync(fd_) != 0) Fail("fsync", errno);
  MaybeKillAtStep();
  if (::close(fd_) != 0) {
    fd_ = -1;
    Fail("closing", errno);
  }
  fd_ = -1;
  if (::rename(temp_.c_str(), target_.c_str()) != 0)
    Fail(fmt::format("renaming {} over it", temp_.filename().string()), errno);
  committed_ = true;
  MaybeKillAtStep();
  // The rename is durable once the folder's entry is on disk.
  const fs::path folder = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    (void)::fsync(dir);
    ::close(dir);
  }
  MaybeKillAtStep();
}

void WriteFileAtomically(const fs::path& path, std::string_view content) {
  AtomicOutputFile out(path);
  // Two writes, so that a kill between them (the test hook) finds half a temporary file.
  const std::size_t half = content.size() / 2;
  out.Write(content.substr(0, half));
  out.stream().flush();
  if (!out.stream()) out.Write({});  // reports the error
  MaybeKillAtStep();
  out.Write(content.substr(half));
  out.Commit();
}

namespace {

struct Identity {
  bool exists = false;
  bool folder = false;
  bool stream = false;  // a device, pipe or socket (/dev/stdout, a terminal): not a file to protect
  dev_t dev = 0;
  ino_t ino = 0;
  fs::path normal;  // absolute, lexically normal, symlinks of existing parents resolved
};

Identity Identify(const fs::path& p) {
  Identity id;
  struct stat st {};
  if (::stat(p.c_str(), &st) == 0) {
    id.exists = true;
    id.folder = S_ISDIR(st.st_mode);
    id.stream = S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode);
    id.dev = st.st_dev;
    id.ino = st.st_ino;
  }
  std::error_code ec;
  id.normal = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) id.normal = fs::absolute(p).lexically_normal();
  return id;
}

std::string Shown(const NamedPath& n) {
  return n.option.empty() ? fmt::format("'{}'", n.path.string()) : fmt::format("{} '{}'", n.option, n.path.string());
}

bool Same(const Identity& a, const Identity& b) {
  // `-i /dev/stdin --json /dev/stdout` on a terminal names one device twice, and that is fine.
  if (a.stream || b.stream) return false;
  if (a.exists && b.exists) return a.dev == b.dev && a.ino == b.ino;
  return a.normal == b.normal;
}

}  // namespace

void RefuseOutputsThatAreInputs(std::span<const NamedPath> inputs, std::span<const NamedPath> outputs) {
  std::vector<Identity> in_ids;
  in_ids.reserve(inputs.size());
  for (const auto& i : inputs) in_ids.push_back(Identify(i.path));
  std::vector<Identity> out_ids;
  for (std::size_t o = 0; o < outputs.size(); ++o) {
    const auto id = Identify(outputs[o].path);
    if (id.folder)
      throw OutputFileError(
          fmt::format("{} is a folder, not a file to write; nothing was read or written", Shown(outputs[o])));
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      if (Same(id, in_ids[i]))
        throw OutputFileError(
            fmt::format("{} is the same file as the input {}: writing it would destroy the input; "
                        "nothing was read or written",
                        Shown(outputs[o]), Shown(inputs[i])));
    }
    for (std::size_t p = 0; p < out_ids.size(); ++p) {
      if (Same(id, out_ids[p]))
        throw OutputFileError(fmt::format("{} and {} are the same file; nothing was read or written", Shown(outputs[p]),
                                          Shown(outputs[o])));
    }
    out_ids.push_back(id);
  }
}

}  // namespace underfoot::io
