#include "underfoot/io/output_file.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace underfoot::io {
namespace {

namespace fs = std::filesystem;

class OutputFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("underfoot_output_file_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static void Put(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }
  // Files in the folder other than the ones named (a temporary file left behind).
  std::size_t Entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }
  fs::path dir_;
};

TEST_F(OutputFileTest, WritesAndReplacesLeavingNoTemporaryFile) {
  const auto target = dir_ / "out.json";
  WriteFileAtomically(target, "first\n");
  EXPECT_EQ(Read(target), "first\n");
  WriteFileAtomically(target, "second, longer\n");
  EXPECT_EQ(Read(target), "second, longer\n");
  EXPECT_EQ(Entries(), 1U);
  AtomicOutputFile out(target);
  out.stream() << "streamed " << 42 << '\n';
  EXPECT_EQ(Read(target), "second, longer\n") << "the target is untouched until Commit";
  out.Commit();
  EXPECT_EQ(Read(target), "streamed 42\n");
  EXPECT_EQ(Entries(), 1U);
}

TEST_F(OutputFileTest, AnAbandonedWriteKeepsTheOldFileAndRemovesTheTemporary) {
  const auto target = dir_ / "model.model";
  Put(target, "old");
  {
    AtomicOutputFile out(target);
    out.Write("half of a new mod");
    EXPECT_EQ(Entries(), 2U);  // the temporary file beside the target
  }                            // destroyed without Commit (an exception on the way)
  EXPECT_EQ(Read(target), "old");
  EXPECT_EQ(Entries(), 1U);
}

TEST_F(OutputFileTest, APlantedSymlinkOrTemporaryNameIsNeverWrittenThrough) {
  const auto victim = dir_ / "victim.txt";
  Put(victim, "precious");
  const auto target = dir_ / "recipe.toml";
  Put(target, "a = 1\n");
  // The names an older writer used: RECIPE.tmp, and a symlink in place of the target itself.
  fs::create_symlink(victim, dir_ / "recipe.toml.tmp");
  WriteFileAtomically(target, "a = 2\n");
  EXPECT_EQ(Read(victim), "precious");
  EXPECT_EQ(Read(target), "a = 2\n");
  EXPECT_TRUE(fs::is_symlink(dir_ / "recipe.toml.tmp"));
  // A symlink as the target is replaced by the new file; what it pointed to is untouched.
  const auto link = dir_ / "link.json";
  fs::create_symlink(victim, link);
  WriteFileAtomically(link, "{}\n");
  EXPECT_FALSE(fs::is_symlink(link));
  EXPECT_EQ(Read(victim), "precious");
}

TEST_F(OutputFileTest, ADeviceOrAPipeIsWrittenInPlaceAndChecked) {
  EXPECT_NO_THROW(WriteFileAtomically("/dev/null", "discarded\n"));
  try {
    WriteFileAtomically("/dev/full", std::string(100, 'x'));
    FAIL() << "a write to /dev/full succeeded";
  } catch (const OutputFileError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full: writing failed: no space left on the device"), std::string::npos)
        << e.what();
  }
  const auto fifo = dir_ / "fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const pid_t reader = ::fork();
  ASSERT_GE(reader, 0);
  if (reader == 0) {
    std::ifstream in(fifo, std::ios::binary);
    std::ostringstream got;
    got << in.rdbuf();
    ::_exit(got.str() == "through a pipe\n" ? 0 : 1);
  }
  WriteFileAtomically(fifo, "through a pipe\n");
  int status = 0;
  ASSERT_EQ(::waitpid(reader, &status, 0), reader);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(Entries(), 1U) << "no temporary file beside a pipe";
  // One device named as input and output (a terminal as stdin and stdout) is not a file to protect.
  const std::vector<NamedPath> in = {{"-i", "/dev/null"}};
  const std::vector<NamedPath> out = {{"--json", "/dev/null"}};
  EXPECT_NO_THROW(RefuseOutputsThatAreInputs(in, out));
}

TEST_F(OutputFileTest, KeepsTheTargetsPermissionBits) {
  const auto target = dir_ / "health.json";
  Put(target, "{}");
  fs::permissions(target, fs::perms::owner_read | fs::perms::owner_write);
  WriteFileAtomically(target, "{\"a\":1}");
  EXPECT_EQ(fs::status(target).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
}

TEST_F(OutputFileTest, FailuresNameTheFileAndTheReason) {
  try {
    WriteFileAtomically(dir_ / "no_such_folder" / "x.json", "x");
    FAIL() << "expected an error";
  } catch (const OutputFileError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_folder/x.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
  }
  fs::create_directories(dir_ / "a_folder");
  EXPECT_THROW(WriteFileAtomically(dir_ / "a_folder", "x"), OutputFileError);
}

TEST_F(OutputFileTest, AFileSizeLimitIsAnErrorAndTheOldFileStays) {
  const auto target = dir_ / "big.model";
  Put(target, "old model");
  // In a child process: the limit and SIGXFSZ ignored (as main() does) apply to it alone.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    try {
      WriteFileAtomically(target, std::string(100000, 'x'));
      ::_exit(2);  // should not succeed
    } catch (const OutputFileError& e) {
      const std::string what = e.what();
      ::_exit(what.find("file too large") != std::string::npos && what.find("big.model") != std::string::npos ? 0 : 3);
    }
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(Read(target), "old model");
  EXPECT_EQ(Entries(), 1U);
}

TEST_F(OutputFileTest, AnOutputThatIsAnInputIsRefused) {
  const auto rec = dir_ / "walk.csv";
  Put(rec, "left,right\n");
  const std::vector<NamedPath> inputs = {{"-i", rec}, {"--data", dir_}};
  // The same file by another spelling, through a symlink and through a hard link.
  fs::create_symlink(rec, dir_ / "alias.csv");
  fs::create_hard_link(rec, dir_ / "hard.csv");
  for (const auto& spelling : {rec, dir_ / "." / "walk.csv", dir_ / "alias.csv", dir_ / "hard.csv"}) {
    const std::vector<NamedPath> outputs = {{"-o", spelling}};
    try {
      RefuseOutputsThatAreInputs(inputs, outputs);
      ADD_FAILURE() << spelling << " was not refused";
    } catch (const OutputFileError& e) {
      EXPECT_NE(std::string(e.what()).find("same file as the input -i"), std::string::npos) << e.what();
    }
  }
  // Two outputs that are one file, a not-yet-existing one included.
  const std::vector<NamedPath> twice = {{"--json", dir_ / "r.json"}, {"--html", dir_ / "sub" / ".." / "r.json"}};
  EXPECT_THROW(RefuseOutputsThatAreInputs(inputs, twice), OutputFileError);
  // An output inside an input folder, and distinct files, are fine.
  const std::vector<NamedPath> fine = {{"-o", dir_ / "model.model"}, {"--json", dir_ / "r.json"}};
  EXPECT_NO_THROW(RefuseOutputsThatAreInputs(inputs, fine));
  const std::vector<NamedPath> folder = {{"-o", dir_}};
  EXPECT_THROW(RefuseOutputsThatAreInputs({}, folder), OutputFileError);
}

}  // namespace
}  // namespace underfoot::io
