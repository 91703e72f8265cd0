// io::ReadInputFile / ReadInputHead / InputLineReader: the bounds on a regular file, a pipe, an
// endless line (/dev/zero, a FIFO), open failures with errno's text; and every CSV reader that has
// a header refusing a column named twice with file:line:column and the name.
#include "underfoot/io/input_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "support/scratch_dir.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/impact_pad_csv.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/numeric_csv.hpp"
#include "underfoot/io/wheel_energy_csv.hpp"

namespace underfoot::io {
namespace {

namespace fs = std::filesystem;

fs::path Dir() { return test_support::ScratchDir("uf_input_file"); }

fs::path Write(const std::string& name, const std::string& text) {
  const auto p = Dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

template <class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

constexpr InputLimits kSmall{100, 10, "a test file"};

TEST(InputFile, ReadsAFileWithinItsBounds) {
  const auto p = Write("ok.txt", "0123456789\nabc\n\nlast");
  EXPECT_EQ(ReadInputFile(p, kSmall), "0123456789\nabc\n\nlast");
  EXPECT_EQ(ReadInputFile(Write("empty.txt", ""), kSmall), "");
  EXPECT_EQ(ReadInputHead(p, 100), "0123456789\n");
  EXPECT_EQ(ReadInputHead(p, 4), "0123");
}

TEST(InputFile, ARegularFileOverTheBoundIsRefusedBeforeReading) {
  const auto p = Write("big.txt", std::string(101, '\n'));
  const std::string e = ErrorOf([&] { (void)ReadInputFile(p, kSmall); });
  EXPECT_NE(e.find(p.string() + ": the file has 101 bytes, more than 100 bytes, the bound for a test file"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("docs/formats.md \"Bounds\""), std::string::npos) << e;
  EXPECT_EQ(ReadInputFile(Write("edge.txt", std::string(100, '\n')), kSmall).size(),
            100U);  // the bound itself is allowed
  const std::string lines = ErrorOf([&] { InputLineReader r(p, kSmall); });
  EXPECT_NE(lines.find("more than 100 bytes"), std::string::npos) << lines;
}

TEST(InputFile, ALineOverTheBoundIsRefusedNamingTheLine) {
  const auto p = Write("long.txt", "short\n0123456789\n01234567890\nx\n");
  const std::string e = ErrorOf([&] { (void)ReadInputFile(p, kSmall); });
  EXPECT_NE(e.find(p.string() + ":3: a line longer than 10 bytes without a line end, the bound for a test file"),
            std::string::npos)
      << e;
  // The same for a last line without '\n', and through the line reader.
  const auto q = Write("long_last.txt", "a\n01234567890");
  EXPECT_NE(ErrorOf([&] { (void)ReadInputFile(q, kSmall); }).find(":2: a line longer than 10 bytes"),
            std::string::npos);
  InputLineReader r(p, kSmall);
  std::string line;
  ASSERT_TRUE(r.Next(line));
  EXPECT_EQ(line, "short");
  ASSERT_TRUE(r.Next(line));
  EXPECT_EQ(line, "0123456789");
  const std::string e2 = ErrorOf([&] { (void)r.Next(line); });
  EXPECT_NE(e2.find(p.string() + ":3: a line longer than 10 bytes"), std::string::npos) << e2;
}

TEST(InputFile, TheLineReaderGivesWhatGetlineGives) {
  const auto p = Write("lines.txt", "a\r\n\nbc\nlast");
  InputLineReader r(p, kSmall);
  std::vector<std::string> got;
  std::string line;
  while (r.Next(line)) got.push_back(line);
  EXPECT_EQ(got, (std::vector<std::string>{"a\r", "", "bc", "last"}));
  EXPECT_EQ(r.line_number(), 4U);
  InputLineReader e(Write("final_nl.txt", "x\n"), kSmall);
  ASSERT_TRUE(e.Next(line));
  EXPECT_FALSE(e.Next(line));
  // Lines across many chunks (64 KiB each) come out whole.
  std::string big;
  for (int i = 0; i < 20000; ++i) big += std::to_string(i) + "\n";
  InputLineReader b(Write("many.txt", big), {1 << 20, 16, "a test file"});
  int n = 0;
  while (b.Next(line)) {
    ASSERT_EQ(line, std::to_string(n));
    ++n;
  }
  EXPECT_EQ(n, 20000);
}

TEST(InputFile, AnEndlessInputStopsAtTheLineBound) {
  const auto start = std::chrono::steady_clock::now();
  const std::string e = ErrorOf([] { (void)ReadInputFile("/dev/zero", {1 << 30, 1000, "a test file"}); });
  EXPECT_NE(e.find("/dev/zero:1: a line longer than 1000 bytes without a line end"), std::string::npos) << e;
  const std::string e2 = ErrorOf([] {
    InputLineReader r("/dev/zero", {1 << 30, 1000, "a test file"});
    std::string line;
    while (r.Next(line)) {
    }
  });
  EXPECT_NE(e2.find("/dev/zero:1: a line longer than 1000 bytes"), std::string::npos) << e2;
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  // Short lines forever: the total bound stops it.
  const auto fifo = Dir() / "fifo";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    // SIGPIPE blocked in this thread: once the reader gives up, write() fails with EPIPE instead.
    sigset_t pipe;
    sigemptyset(&pipe);
    sigaddset(&pipe, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe, nullptr);
    const int fd = ::open(fifo.c_str(), O_WRONLY);
    if (fd < 0) return;
    const std::string lines(4096, '\n');
    for (int i = 0; i < 100; ++i) {
      if (::write(fd, lines.data(), lines.size()) < 0) break;  // EPIPE once the reader gave up
    }
    ::close(fd);
  });
  const std::string e3 = ErrorOf([&] { (void)ReadInputFile(fifo, {10000, 10, "a test file"}); });
  writer.join();
  EXPECT_NE(e3.find(fifo.string() + ": more than 10000 bytes read, the bound for a test file"), std::string::npos)
      << e3;
}

TEST(InputFile, OpenFailuresGiveTheSystemsReason) {
  const std::string missing = ErrorOf([] { (void)ReadInputFile("/nonexistent/dir/x.csv", kSmall); });
  EXPECT_EQ(missing, "/nonexistent/dir/x.csv: cannot open: No such file or directory");
  EXPECT_EQ(ErrorOf([] { (void)ReadInputFile(fs::temp_directory_path(), kSmall); }),
            fs::temp_directory_path().string() + ": cannot read: Is a directory");
  if (::geteuid() != 0) {  // root reads any file
    const auto p = Write("secret.txt", "x");
    fs::permissions(p, fs::perms::none);
    EXPECT_EQ(ErrorOf([&] { (void)ReadInputFile(p, kSmall); }), p.string() + ": cannot open: Permission denied");
  }
  // Every reader passes the reason on, as its own error type.
  const auto expect = std::string("/nonexistent/x: cannot open: No such file or directory");
  EXPECT_THROW((void)ReadFootForceCsv("/nonexistent/x"), CsvError);
  EXPECT_EQ(ErrorOf([] { (void)ReadFootForceCsv("/nonexistent/x"); }), expect);
  EXPECT_THROW((void)ReadImpactPadCsv("/nonexistent/x"), ImpactPadCsvError);
  EXPECT_EQ(ErrorOf([] { (void)ReadImpactPadCsv("/nonexistent/x"); }), expect);
  EXPECT_THROW((void)ReadWheelEnergyCsv("/nonexistent/x"), WheelEnergyCsvError);
  EXPECT_EQ(ErrorOf([] { (void)ReadWheelEnergyCsv("/nonexistent/x"); }), expect);
  EXPECT_EQ(ErrorOf([] { (void)ReadNumericCsv("/nonexistent/x"); }), expect);
  EXPECT_THROW((void)ReadModelFile("/nonexistent/x", "foot_force"), ModelFileError);
  EXPECT_EQ(ErrorOf([] { (void)ReadModelFile("/nonexistent/x", "foot_force"); }), expect);
  EXPECT_THROW((void)ReadModelFileKind("/nonexistent/x"), ModelFileError);
  EXPECT_EQ(ErrorOf([] { (void)ReadModelFileKind("/nonexistent/x"); }), expect);
}

TEST(InputFile, EveryReaderStopsOnAnEndlessLine) {
  // /dev/zero as each kind of input: a bounded message, never an allocation without a bound.
  EXPECT_NE(ErrorOf([] { (void)ReadFootForceCsv("/dev/zero"); }).find("/dev/zero:1: a line longer than 64 KiB"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { (void)ReadNumericCsv("/dev/zero"); }).find("the bound for a recording CSV"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { (void)ReadWheelEnergyCsv("/dev/zero"); }).find("a line longer than 64 KiB"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { (void)ReadImpactPadCsv("/dev/zero"); }).find("the bound for an impact-pad frame file"),
            std::string::npos);
  // The model's header is read alone, 256 bytes at most.
  EXPECT_NE(ErrorOf([] { (void)ReadModelFileKind("/dev/zero"); }).find("not an Underfoot model file"),
            std::string::npos);
}

TEST(InputFile, ModelFileSizeIsBoundedByWhatIsThere) {
  // A header that promises a huge payload is refused by the bytes present, not by an allocation.
  const auto p = Write("huge.model", "UNDERFOOT-MODEL 1 foot_force 18446744073709551615 00000000\n{}");
  const std::string e = ErrorOf([&] { (void)ReadModelFile(p, "foot_force"); });
  EXPECT_NE(e.find("truncated: the header promises 18446744073709551615 payload bytes, the file has 2"),
            std::string::npos)
      << e;
}

// ---- A header naming a column twice: refused with file:line:column and the name, in every reader.

TEST(DuplicateHeaderColumns, AreRefusedByEveryCsvReader) {
  const auto ff = Write("dup_ff.csv", "time_s,left,left,label,trial\n0,1,2,wood,0\n");
  EXPECT_EQ(ErrorOf([&] { (void)ReadFootForceCsv(ff); }),
            ff.string() + ":1:13: column 'left' appears twice in the header (first at column 8)");
  const auto num = Write("dup_num.csv", "time, a,b,a\n0,1,2,3\n");
  EXPECT_EQ(ErrorOf([&] { (void)ReadNumericCsv(num); }),
            num.string() + ":1:11: column 'a' appears twice in the header (first at column 7)");
  const auto ip = Write("dup_ip.csv", "# comment\nclock,time_s,time_s\nf,0,0,0\n");
  EXPECT_EQ(ErrorOf([&] { (void)ReadImpactPadCsv(ip); }),
            ip.string() + ":2:14: column 'time_s' appears twice in the header (first at column 7)");
  std::string we_header = WheelEnergyHeader(true);
  we_header.replace(we_header.find("speed_1"), 7, "speed_0");
  const auto we = Write("dup_we.csv", we_header + "\n");
  const std::string e = ErrorOf([&] { (void)ReadWheelEnergyCsv(we); });
  EXPECT_NE(e.find(we.string() + ":1:"), std::string::npos) << e;
  EXPECT_NE(e.find(": column 'speed_0' appears twice in the header (first at column "), std::string::npos) << e;
  // The column numbers are those of the line as written.
  const std::size_t second = we_header.find("speed_0", we_header.find("speed_0") + 1) + 1;
  EXPECT_NE(e.find(fmt::format(":1:{}: column", second)), std::string::npos) << e;
}

TEST(DuplicateHeaderColumns, ALiveStreamHeaderWithADuplicateIsARefusedLine) {
  ImpactPadLineParser ip;
  EXPECT_EQ(ip.Parse("clock,a,a"), ImpactPadLineKind::kError);
  EXPECT_EQ(ip.error().problem, ImpactPadLineProblem::kBadHeader);
  EXPECT_EQ(ip.error().column, 9U);
  EXPECT_EQ(ip.Parse("clock,time_s,values"), ImpactPadLineKind::kComment);  // the refused line changed no state
  WheelEnergyLineParser we;
  EXPECT_EQ(we.Parse("time_s,time_s"), WheelEnergyLineKind::kError);
  EXPECT_EQ(we.error().problem, WheelEnergyLineProblem::kBadHeader);
  EXPECT_EQ(we.Parse(WheelEnergyHeader(false)), WheelEnergyLineKind::kComment);
}

}  // namespace
}  // namespace underfoot::io
