// io::ReadNumericCsv: the HapMat shape (header, trailing blank line, CRLF, BOM) read exactly, and
// every refused input named by file:line:column and what was expected.
#include "underfoot/io/numeric_csv.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/scratch_dir.hpp"

namespace underfoot::io {
namespace {

std::filesystem::path Write(const std::string& name, const std::string& text) {
  const auto p = test_support::ScratchDir("uf_numeric_csv") / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string ErrorOf(const std::filesystem::path& p, std::span<const std::string_view> required = {}) {
  try {
    (void)ReadNumericCsv(p, required);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(NumericCsv, ReadsTheHapMatShape) {
  const auto p =
      Write("ok.csv", "\xEF\xBB\xBFtime,accel_x, accel_y\r\n0.00,0.003756,-0.000092\r\n0.01, +1e-3 ,-2\r\n\r\n");
  const auto t = ReadNumericCsv(p);
  ASSERT_EQ(t.columns, (std::vector<std::string>{"time", "accel_x", "accel_y"}));
  ASSERT_EQ(t.rows, 2U);
  EXPECT_EQ(t.At(0, 1), 0.003756);
  EXPECT_EQ(t.At(1, 1), 1e-3);
  EXPECT_EQ(t.At(1, 2), -2.0);
  EXPECT_EQ(t.line, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(t.Column("accel_y"), 2U);
}

TEST(NumericCsv, RefusalsNameFileLineColumnAndExpectation) {
  struct Case {
    const char* text;
    const char* needle;
  };
  const std::array<Case, 9> cases = {{
      {"0.5,1.25\n1,2\n",
       ":1:1: the first line holds numbers, not column names: a CSV without a header row is refused"},
      {"a,b\n1,2\n3\n", ":3:2: 1 fields, expected 2 (a,b)"},
      {"a,b\n1,2,3\n", ":2:5: more than 2 fields"},
      {"a,b\n1,x2\n", ":2:3: 'x2' in column 'b' is not a number"},
      {"a,b\n1,nan\n", ":2:3: 'nan' in column 'b' is not finite"},
      {"a,b\n1,1e999\n", "not finite"},
      {"a,,b\n", ":1:3: header field 2 is empty"},
      {"a,a\n", "column 'a' appears twice"},
      {"a,b\n1,\x01\x02\n", "'\\x01\\x02' in column 'b'"},
  }};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto p = Write("bad" + std::to_string(i) + ".csv", cases[i].text);
    const std::string e = ErrorOf(p);
    EXPECT_NE(e.find(p.string()), std::string::npos) << e;
    EXPECT_NE(e.find(cases[i].needle), std::string::npos) << "case " << i << ": " << e;
  }
  EXPECT_NE(ErrorOf(Write("empty.csv", "")).find("empty file"), std::string::npos);
  EXPECT_NE(ErrorOf("/nonexistent/x.csv").find("cannot open"), std::string::npos);
  constexpr std::array<std::string_view, 1> kNeed = {"gyro_x"};
  const std::string missing = ErrorOf(Write("cols.csv", "time,accel_x\n0,1\n"), kNeed);
  EXPECT_NE(missing.find("no column 'gyro_x' (the header has: time, accel_x)"), std::string::npos) << missing;
  const std::string longline = ErrorOf(Write("long.csv", "a\n" + std::string(70000, '1') + "\n"));
  EXPECT_NE(longline.find(":2: a line longer than 64 KiB"), std::string::npos) << longline;
  // In memory, the parser keeps the same line bound.
  const std::string inmemory = [] {
    try {
      (void)ParseNumericCsv("a\n" + std::string(70000, '1') + "\n", "mem.csv");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(inmemory.find("mem.csv:2:1: line of 70000 bytes"), std::string::npos) << inmemory;
}

}  // namespace
}  // namespace underfoot::io
