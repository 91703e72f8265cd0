#include "underfoot/io/model_file.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "underfoot/io/crc32.hpp"

namespace underfoot::io {
namespace {

std::string Image(const nlohmann::json& payload, const std::string& kind = "foot_force") {
  const auto path =
      std::filesystem::temp_directory_path() / ("underfoot_model_file_test_" + std::to_string(::getpid()) + ".model");
  WriteModelFile(path, kind, payload);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  std::filesystem::remove(path);
  return s.str();
}

std::string ErrorOf(const std::string& image, const std::string& kind = "foot_force") {
  try {
    ParseModelFile(image, kind, "m.model");
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "";
}

TEST(Crc32, CheckValue) { EXPECT_EQ(Crc32("123456789"), 0xCBF43926U); }

TEST(ModelFile, RoundTrip) {
  const nlohmann::json payload = {{"a", 1}, {"b", {1.5, 2.5}}};
  EXPECT_EQ(ParseModelFile(Image(payload), "foot_force", "m"), payload);
}

TEST(ModelFile, RefusesNewerFormatVersion) {
  std::string img = Image({{"a", 1}});
  img.replace(img.find(" 1 "), 3, " 2 ");
  const auto err = ErrorOf(img);
  EXPECT_NE(err.find("model format version 2 is newer"), std::string::npos) << err;
  EXPECT_NE(err.find("m.model"), std::string::npos) << err;
}

TEST(ModelFile, RefusesTruncatedFile) {
  const std::string img = Image({{"values", std::vector<double>(50, 3.25)}});
  const auto err = ErrorOf(img.substr(0, img.size() - 10));
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
}

TEST(ModelFile, RefusesTamperedPayload) {
  std::string img = Image({{"values", std::vector<double>(5, 3.25)}});
  img[img.rfind("3.25")] = '4';
  const auto err = ErrorOf(img);
  EXPECT_NE(err.find("checksum mismatch"), std::string::npos) << err;
}

TEST(ModelFile, RefusesOtherKindsAndGarbage) {
  EXPECT_NE(ErrorOf(Image({{"a", 1}}, "impact_pad")).find("'impact_pad' model"), std::string::npos);
  EXPECT_NE(ErrorOf("hello world\n{}").find("not an Underfoot model file"), std::string::npos);
  EXPECT_NE(ErrorOf("").find("not an Underfoot model file"), std::string::npos);
  EXPECT_NE(ErrorOf("UNDERFOOT-MODEL 1 foot_force\n{}").find("damaged header"), std::string::npos);
  std::string extra = Image({{"a", 1}}) + "junk";
  EXPECT_NE(ErrorOf(extra).find("unexpected bytes"), std::string::npos);
}

// An image with a correct envelope around `body` (the CRC made to match), for payload checks.
std::string Enveloped(const std::string& body) {
  return fmt::format("UNDERFOOT-MODEL 1 foot_force {} {:08x}\n", body.size(), Crc32(body)) + body;
}

// Found by fuzz_model_file: each of these passed the checksum and then crashed a loader or slipped
// through; each is now refused with a ModelFileError naming the file.
TEST(ModelFile, RefusesPayloadsThatPassTheChecksumButAreUnsafe) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE(ErrorOf(Enveloped(deep)).find("m.model: payload nested more than 64 levels deep"), std::string::npos);
  EXPECT_EQ(ErrorOf(Enveloped(std::string(63, '[') + std::string(63, ']'))), "");
  const std::string nul = std::string("{\"a\":1}") + '\0' + "garbage";
  EXPECT_NE(ErrorOf(Enveloped(nul)).find("m.model: payload is not valid JSON: a NUL byte at payload offset 7"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Enveloped("{\"a\":1e400}")).find("m.model: payload is not valid JSON"), std::string::npos);
}

TEST(ModelFile, MissingFileNamesThePath) {
  try {
    ReadModelFile("/nonexistent/dir/x.model", "foot_force");
    FAIL() << "no error";
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.model"), std::string::npos);
  }
}

}  // namespace
}  // namespace underfoot::io
