#include "underfoot/io/names.hpp"

#include <gtest/gtest.h>

#include <string>

namespace underfoot::io {
namespace {

TEST(Names, TheOneRule) {
  for (const std::string ok : {"asphalt", "CONCRETE", "hard smooth wood", "gravel-2", "sol_béton", "a.b", "x"}) {
    EXPECT_FALSE(NameProblem(ok).has_value()) << ok;
  }
  EXPECT_EQ(NameProblem(""), "is empty");
  EXPECT_EQ(NameProblem("../evil"), "contains a path separator ('/' or '\\')");
  EXPECT_EQ(NameProblem(".."), "contains '..'");
  EXPECT_EQ(NameProblem("a..b"), "contains '..'");
  EXPECT_EQ(NameProblem("a\\b"), "contains a path separator ('/' or '\\')");
  EXPECT_EQ(NameProblem(std::string("a\0b", 3)), "contains a control character (byte 0x00)");
  EXPECT_EQ(NameProblem("bell\a"), "contains a control character (byte 0x07)");
  EXPECT_EQ(NameProblem("del\x7f"), "contains a control character (byte 0x7f)");
  EXPECT_EQ(NameProblem("line\nbreak"), "contains a control character (byte 0x0a)");
  EXPECT_EQ(NameProblem(" padded"), "starts or ends with a space");
  EXPECT_EQ(NameProblem("caf\xc3"), "is not valid UTF-8");  // cut in the middle of a character
  EXPECT_EQ(NameProblem("\xc0\xaf"
                        "etc"),
            "is not valid UTF-8");  // an overlong '/'
  EXPECT_FALSE(NameProblem("caf\xc3\xa9 \xe2\x82\xac").has_value());
  EXPECT_EQ(NameProblem(std::string(kMaxNameBytes, 'a')), std::nullopt);
  EXPECT_EQ(NameProblem(std::string(kMaxNameBytes + 1, 'a')), "is 129 bytes long (at most 128)");
}

TEST(Names, CheckNameNamesThePlaceAndShowsTheNameSafely) {
  try {
    CheckName("../evil\x1b[2J", "class name", "my.toml:12");
    FAIL() << "expected a NameError";
  } catch (const NameError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("my.toml:12: class name '", 0), 0U) << what;
    EXPECT_EQ(what.find('\x1b'), std::string::npos) << "a control character reached the message";
    EXPECT_NE(what.find("\\x1b"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(CheckName("asphalt", "class name", "my.toml:12"));
}

TEST(Names, CsvFieldQuotesAsRfc4180) {
  EXPECT_EQ(CsvField("asphalt"), "asphalt");
  EXPECT_EQ(CsvField(""), "");
  EXPECT_EQ(CsvField("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(CsvField("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(CsvField(" lead"), "\" lead\"");
}

}  // namespace
}  // namespace underfoot::io
