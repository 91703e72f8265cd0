#include "underfoot/io/foot_force_csv.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "support/scratch_dir.hpp"

namespace underfoot::io {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseFootForceCsv(text, "walk.csv");
  } catch (const CsvError& e) {
    return e.what();
  }
  return "";
}

constexpr const char* kHeader = "time_s,left,right,label,trial\n";

TEST(FootForceCsv, ParsesTrialsAndClasses) {
  const std::string text = std::string(kHeader) +
                           "# comment\n0.00,1,500,wood,0\n0.05,2,501,wood,0\n\n0.00,3,10,foam,0\n0.05,4,11,foam,0\n"
                           "0.00,5,12,wood,1\n";
  const auto rec = ParseFootForceCsv(text, "walk.csv");
  ASSERT_EQ(rec.trials.size(), 3U);
  EXPECT_EQ(rec.classes, (std::vector<std::string>{"wood", "foam"}));
  EXPECT_EQ(rec.trials[0].rows.size(), 2U);
  EXPECT_EQ(rec.trials[0].rows[1].right, 501);
  EXPECT_EQ(rec.trials[1].label, "foam");
  EXPECT_EQ(rec.trials[2].trial, 1);
  EXPECT_EQ(rec.trials[1].first_line, 6U);
}

TEST(FootForceCsv, ErrorsNameFileLineAndColumn) {
  const std::string h(kHeader);
  EXPECT_EQ(ErrorOf("time,left,right\n0,1,2\n"),
            "walk.csv:1: expected the header 'time_s,left,right,label,trial', found 'time,left,right'");
  EXPECT_EQ(ErrorOf(h + "0.00,1,2,wood\n"), "walk.csv:2: expected 5 columns (time_s,left,right,label,trial), found 4");
  EXPECT_EQ(ErrorOf(h + "0.00,abc,2,wood,0\n"),
            "walk.csv:2:6: column 'left': expected an integer ADC count 0..1023, found 'abc'");
  EXPECT_EQ(ErrorOf(h + "0.00,1,1024,wood,0\n"),
            "walk.csv:2:8: column 'right': expected an integer ADC count 0..1023, found '1024'");
  EXPECT_EQ(ErrorOf(h + "nan,1,2,wood,0\n"),
            "walk.csv:2:1: column 'time_s': expected a finite time in seconds, found 'nan'");
  EXPECT_EQ(ErrorOf(h + "inf,1,2,wood,0\n"),
            "walk.csv:2:1: column 'time_s': expected a finite time in seconds, found 'inf'");
  EXPECT_EQ(ErrorOf(h + "0.00,1,2,wo od,0\n"),
            "walk.csv:2:10: column 'label': expected a surface name of letters, digits, '_' or '-', found 'wo od'");
  EXPECT_EQ(ErrorOf(h + "0.00,1,2,wood,-1\n"), "walk.csv:2:15: column 'trial': expected a trial id >= 0, found '-1'");
  EXPECT_NE(
      ErrorOf(h + "0.00,1,2,wood,0\n0.50,1,2,wood,0\n").find("walk.csv:3:1: column 'time_s': gap in the recording"),
      std::string::npos);
  EXPECT_NE(ErrorOf(h + "0.05,1,2,wood,0\n0.00,1,2,wood,0\n").find("walk.csv:3:1: column 'time_s': time must increase"),
            std::string::npos);
  EXPECT_NE(ErrorOf(h + "0.00,1,2,wood,0\n0.00,1,2,foam,0\n0.05,1,2,wood,0\n").find("must be contiguous"),
            std::string::npos);
  EXPECT_EQ(ErrorOf(""), "walk.csv: empty file, expected the header 'time_s,left,right,label,trial'");
  EXPECT_EQ(ErrorOf(h), "walk.csv: no data rows after the header");
}

TEST(FootForceCsv, WriteThenReadIsIdentical) {
  FootForceRecording rec;
  rec.classes = {"wood"};
  rec.trials.push_back({"wood", 3, {{0.0, 1, 2}, {0.05, 1023, 0}, {0.1, 7, 8}}, 0});
  const auto path =
      std::filesystem::temp_directory_path() / ("underfoot_csv_test_" + std::to_string(::getpid()) + ".csv");
  WriteFootForceCsv(path, rec);
  const auto back = ReadFootForceCsv(path);
  std::filesystem::remove(path);
  ASSERT_EQ(back.trials.size(), 1U);
  EXPECT_EQ(back.trials[0].trial, 3);
  ASSERT_EQ(back.trials[0].rows.size(), 3U);
  EXPECT_EQ(back.trials[0].rows[1].left, 1023);
  EXPECT_DOUBLE_EQ(back.trials[0].rows[2].time_s, 0.1);
}

TEST(FootForceCsv, DatasetLayoutIsAFolderPerSurfaceAndAFilePerWalk) {
  FootForceRecording rec;
  rec.classes = {"wood", "foam"};
  rec.trials.push_back({"wood", 0, {{0.0, 1, 2}, {0.05, 1023, 0}}, 0});
  rec.trials.push_back({"foam", 0, {{0.0, 3, 4}, {0.05, 5, 6}}, 0});
  rec.trials.push_back({"wood", 12, {{0.0, 7, 8}, {0.05, 9, 10}, {0.1, 11, 12}}, 0});
  const auto dir = test_support::ScratchDir("uf_foot_force_dataset") / "walks";
  const auto files = WriteFootForceDataset(dir, rec);
  ASSERT_EQ(files.size(), 3U);
  EXPECT_EQ(files[0], dir / "wood" / "walk_00.csv");
  EXPECT_EQ(files[1], dir / "foam" / "walk_00.csv");
  EXPECT_EQ(files[2], dir / "wood" / "walk_12.csv");
  std::ifstream in(files[2]);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "time_s,left,right\n0.000,7,8\n0.050,9,10\n0.100,11,12\n");
  // A surface name that cannot be a folder, or a second walk with the same trial, is refused by name.
  for (const std::string bad : {"a/b", "..", ".", ""}) {
    FootForceRecording r = rec;
    r.trials[1].label = bad;
    try {
      (void)WriteFootForceDataset(dir, r);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const CsvError& e) {
      EXPECT_NE(std::string(e.what()).find("walk 2 (surface '"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cannot be a folder name"), std::string::npos) << e.what();
    }
  }
  // Nothing was written for the refused recordings (checked before the first file).
  const auto fresh = test_support::ScratchDir("uf_foot_force_dataset") / "refused";
  FootForceRecording late = rec;
  late.trials[2].label = "a/b";
  EXPECT_THROW((void)WriteFootForceDataset(fresh, late), CsvError);
  EXPECT_FALSE(std::filesystem::exists(fresh));
  FootForceRecording twice = rec;
  twice.trials[2].trial = 0;
  try {
    (void)WriteFootForceDataset(dir, twice);
    ADD_FAILURE() << "two walks of one surface and trial were accepted";
  } catch (const CsvError& e) {
    EXPECT_NE(std::string(e.what()).find("walk 3 (surface 'wood', trial 0): a second walk"), std::string::npos)
        << e.what();
  }
}

TEST(FootForceStreamLine, ParsesBothForms) {
  const auto two = ParseFootForceStreamLine(" 12, 1023\r", 1023);
  ASSERT_EQ(two.status, FootForceStreamLine::Status::kOk);
  EXPECT_FALSE(two.has_sequence);
  EXPECT_EQ(two.left, 12);
  EXPECT_EQ(two.right, 1023);
  const auto three = ParseFootForceStreamLine("4294967295,0,7", 1023);
  ASSERT_EQ(three.status, FootForceStreamLine::Status::kOk);
  EXPECT_TRUE(three.has_sequence);
  EXPECT_EQ(three.sequence, 4294967295U);
  EXPECT_EQ(three.left, 0);
  EXPECT_EQ(three.right, 7);
}

// One row per bad-input kind of docs/stream.md's policy table (text protocol): status, the 1-based
// column of the problem and the message.
TEST(FootForceStreamLine, NamesTheColumnOfEachProblem) {
  struct Case {
    const char* line;
    FootForceStreamLine::Status status;
    std::size_t column;
    const char* error;
  };
  using S = FootForceStreamLine::Status;
  const Case cases[] = {
      {"12", S::kMalformed, 1, "expected 'left,right' or 'seq,left,right' (integers), found 1 field(s) in '12'"},
      {"", S::kMalformed, 1, "expected 'left,right' or 'seq,left,right' (integers), found 1 field(s) in ''"},
      {"1,2,3,4", S::kMalformed, 7, "expected 'left,right' or 'seq,left,right', found more than 3 fields in '1,2,3,4'"},
      {"12,x7", S::kMalformed, 4, "right value 'x7' is not an integer"},
      {"nan,5", S::kMalformed, 1, "left value 'nan' is not an integer"},
      {"5, inf", S::kMalformed, 4, "right value 'inf' is not an integer"},
      {"5,2.5", S::kMalformed, 3, "right value '2.5' is not an integer"},
      {"\x01\xff,5", S::kMalformed, 1, "left value '\\x01\\xff' is not an integer"},
      {"-1,5", S::kOutOfRange, 1, "left value '-1' is not an ADC count 0..1023"},
      {"5,1024", S::kOutOfRange, 3, "right value '1024' is not an ADC count 0..1023"},
      {"4294967296,1,2", S::kOutOfRange, 1, "seq value '4294967296' is not a sequence number 0..4294967295"},
      {"7,1,99999999999999999999", S::kMalformed, 5, "right value '99999999999999999999' is not an integer"},
  };
  for (const auto& c : cases) {
    const auto r = ParseFootForceStreamLine(c.line, 1023);
    EXPECT_EQ(r.status, c.status) << c.line;
    EXPECT_EQ(r.column, c.column) << c.line;
    EXPECT_EQ(r.error, c.error) << c.line;
  }
}

}  // namespace
}  // namespace underfoot::io
