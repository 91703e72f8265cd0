#pragma once
/// Every output file Underfoot writes (models, JSON, HTML, CSV, health counters, sealed recipes)
/// goes through this one mechanism (docs/formats.md, "Outputs"):
///   1. a fresh temporary file `.<name>.tmp-<random>` is created exclusively (O_CREAT | O_EXCL |
///      O_NOFOLLOW) in the target's own folder, so a planted file or symlink is never written through;
///   2. every write is checked (a full disk, a file-size limit or an I/O error is an error naming
///      the target and the operating system's reason);
///   3. the file is flushed and fsynced, renamed over the target, and the folder is fsynced.
/// A failure at any step removes the temporary file and leaves the old target untouched, so a
/// reader finds either the old file or the new one, never a part of one. A process killed between
/// steps may leave a `.<name>.tmp-*` file beside the target; it is never the target itself.
/// An existing target keeps its permission bits; a new one gets 0666 less the umask. A target that
/// is a character device or a pipe (/dev/stdout, /dev/null, a FIFO) has no file to replace: the
/// bytes go straight to it, every write still checked.
#include <cstddef>
#include <filesystem>
#include <memory>
#include <ostream>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::io {

/// Thrown for every output problem; what() names the file and says why (with errno's text).
class OutputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An output being written. Write through `stream()` (or Write), then Commit(); destroying it
/// without Commit() (an exception on the way) removes the temporary file.
class AtomicOutputFile {
 public:
  /// Creates the temporary file beside `target` (the folder must exist). Throws OutputFileError.
  explicit AtomicOutputFile(std::filesystem::path target);
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /// Appends bytes; throws OutputFileError at the first failed write.
  void Write(std::string_view bytes);
  /// An ostream over the file. A failed write sets badbit; Commit() then throws with the reason.
  std::ostream& stream();
  /// Flush, fsync, rename over the target, fsync the folder. Throws OutputFileError (the
  /// temporary file is removed and the target untouched) if any step fails.
  void Commit();

  [[nodiscard]] const std::filesystem::path& target() const { return target_; }

 private:
  class Buffer;
  void Fail(const std::string& what, int error);
  std::filesystem::path target_;
  std::filesystem::path temp_;
  int fd_ = -1;
  bool committed_ = false;
  bool direct_ = false;  // a device or a pipe, written in place
  std::unique_ptr<Buffer> buffer_;
  std::unique_ptr<std::ostream> stream_;
};

/// Writes `content` to `path` atomically (the steps above). Throws OutputFileError.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// One input or output of a command, as the user named it (for messages: "--json out.json").
struct NamedPath {
  std::string option;  ///< "-o", "--json", "--data", ... ("" for a positional argument)
  std::filesystem::path path;
};

/// Refuses, before anything is read or written, a command whose outputs name the same file as one
/// of its inputs or as another output: same device and inode for existing files (hard links and
/// symlinks included), the same normalised absolute path for outputs that do not exist yet. An
/// output that is an existing folder is refused too. Inputs that are folders (--data) are compared
/// as folders: an output may live inside one. Throws OutputFileError naming both options.
void RefuseOutputsThatAreInputs(std::span<const NamedPath> inputs, std::span<const NamedPath> outputs);

}  // namespace underfoot::io
