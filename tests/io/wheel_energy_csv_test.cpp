// Wheel-energy frame lines: lossless round trip with commands and truth, and every kind of refused
// line named by line:column and field.
#include "underfoot/io/wheel_energy_csv.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>

namespace underfoot::io {
namespace {

WheelEnergyCsvFrame Frame(double t, std::string surface = "laminate") {
  WheelEnergyCsvFrame f;
  f.time_s = t;
  f.current_a = {0.25, -0.125, 1e-3};
  f.speed_rad_s = {4.5, -2.25, -2.25};
  f.setpoint_rad_s = {5.0, -2.5, -2.5};
  f.set_vx_m_s = 0.2;
  f.set_vy_m_s = -0.0;
  f.surface = std::move(surface);
  return f;
}

std::string Line(const WheelEnergyCsvFrame& f, bool truth) {
  std::string s;
  AppendWheelEnergyLine(s, f, truth);
  s.pop_back();
  return s;
}

TEST(WheelEnergyCsv, WriteReadRoundTripIsLossless) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  WheelEnergyRecording r;
  r.has_truth = true;
  for (int n = 0; n < 500; ++n) {
    WheelEnergyCsvFrame f;
    f.time_s = n / 30.0 + 1e-12 * (n % 7);
    for (std::size_t m = 0; m < 3; ++m) {
      f.current_a[m] = g(rng) * 0.3;
      f.speed_rad_s[m] = g(rng) * 5;
      f.setpoint_rad_s[m] = std::nextafter(5.0, 6.0) * (m + 1);
    }
    f.set_vx_m_s = 0.2 * std::cos(n * 0.1);
    f.set_vy_m_s = n % 5 == 0 ? -0.0 : 1e-300;
    f.surface = n % 11 == 0 ? "" : (n % 2 ? "artificial_grass" : "gray_linoleum");
    r.frames.push_back(f);
  }
  r.commands = {{0, {WheelEnergyCommandKind::kIdentify, "sand-1"}},
                {250, {WheelEnergyCommandKind::kIdentifyEnd, {}}},
                {250, {WheelEnergyCommandKind::kIdentifyCancel, {}}},
                {500, {WheelEnergyCommandKind::kIdentify, "x"}}};
  const auto path =
      std::filesystem::path(::testing::TempDir()) / ("wheel_energy_rt_" + std::to_string(::getpid()) + ".csv");
  const std::vector<std::string> comments = {"a comment"};
  WriteWheelEnergyCsv(path, r, comments);
  const auto back = ReadWheelEnergyCsv(path);
  EXPECT_EQ(back, r);  // bit for bit (operator== on doubles; -0.0 == 0.0, so check the sign too)
  EXPECT_TRUE(std::signbit(back.frames[0].set_vy_m_s));
  // Without the truth column.
  r.has_truth = false;
  for (auto& f : r.frames) f.surface.clear();
  WriteWheelEnergyCsv(path, r);
  EXPECT_EQ(ReadWheelEnergyCsv(path), r);
  std::filesystem::remove(path);
}

TEST(WheelEnergyCsv, HeaderCommentsCommandsAndTruth) {
  const std::string text = "# c\n" + WheelEnergyHeader(true) + "\r\n!identify grass\n " + Line(Frame(0.0), true) +
                           " \n\n" + Line(Frame(0.1, ""), true) + "\n!identify-end\n";
  const auto r = ParseWheelEnergyCsv(text, "t.csv");
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_TRUE(r.has_truth);
  EXPECT_EQ(r.frames[0].surface, "laminate");
  EXPECT_EQ(r.frames[1].surface, "");
  ASSERT_EQ(r.commands.size(), 2u);
  EXPECT_EQ(r.commands[0].first, 0u);
  EXPECT_EQ(r.commands[0].second.surface, "grass");
  EXPECT_EQ(r.commands[1].first, 2u);
  EXPECT_EQ(r.commands[1].second.kind, WheelEnergyCommandKind::kIdentifyEnd);
  // "undefined" is a truth value too; no header: 12 or 13 fields.
  WheelEnergyLineParser p;
  std::string l = Line(Frame(1.0), false) + ",undefined";
  ASSERT_EQ(p.Parse(l), WheelEnergyLineKind::kFrame);
  EXPECT_EQ(p.frame().surface, "");
  ASSERT_EQ(p.Parse(Line(Frame(2.0), false)), WheelEnergyLineKind::kFrame);
  ASSERT_EQ(p.Parse("+3," + Line(Frame(3.0), false).substr(2)), WheelEnergyLineKind::kFrame);
  EXPECT_EQ(p.frame().time_s, 3.0);
}

// The error of `bad` after the good lines `before` (one parser), as "line:column: ...".
std::string ErrorOf(const std::vector<std::string>& before, const std::string& bad) {
  WheelEnergyLineParser p;
  for (const auto& l : before) {
    const auto k = p.Parse(l);
    EXPECT_NE(k, WheelEnergyLineKind::kError) << l << ": " << p.error().Describe();
  }
  if (p.Parse(bad) != WheelEnergyLineKind::kError) return "(accepted)";
  return p.error().Describe();
}

TEST(WheelEnergyCsv, RefusedLinesNameLineColumnAndField) {
  const std::string h12 = WheelEnergyHeader(false), h13 = WheelEnergyHeader(true);
  const std::string good = Line(Frame(1.0), true);
  const auto expect = [](const std::string& got, const std::string& want) {
    EXPECT_NE(got.find(want), std::string::npos) << got << "\n  expected: " << want;
  };
  expect(ErrorOf({}, "1,2,3"),
         "1:1: a frame has 12 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy) or 13 "
         "(with surface), found 3");
  expect(ErrorOf({h12}, good), "2:1: a frame has 12 fields");
  expect(ErrorOf({h13}, Line(Frame(1.0), false)), "2:1: a frame has 13 fields");
  expect(ErrorOf({}, "nan" + good.substr(1)), "1:1: field 1 'time_s': expected a finite time in seconds, found 'nan'");
  {
    std::string l =
        "0.5,0.1,inf,0.1" + good.substr(good.find(',', good.find(',', good.find(',', good.find(',') + 1) + 1) + 1));
    expect(ErrorOf({}, l), "1:9: field 3 'current_1': expected a finite motor current in A, found 'inf'");
  }
  expect(ErrorOf({}, "0.5,0.1,0.1,0.1,4x,1,1,1,1,1,0.2,0"),
         "1:17: field 5 'speed_0': expected a finite wheel speed in rad/s, found '4x'");
  expect(ErrorOf({}, "0.5,0.1,0.1,0.1,4,1,1,1,1,,0.2,0"),
         "field 10 'setpoint_2': expected a finite speed set-point in rad/s, found ''");
  expect(ErrorOf({}, "0.5,0.1,0.1,0.1,4,1,1,1,1,1,1e999,0"),
         "field 11 'set_vx': expected a finite set velocity in m/s, found '1e999'");
  expect(ErrorOf({}, "0.5,0.1,0.1,0.1,4,1,1,1,1,1,0.2,0,la wn"), "1:35: field 13 'surface': expected a surface name");
  expect(ErrorOf({good}, Line(Frame(0.5), true)),
         "2:1: field 1 'time_s': time 0.5 s is not after the previous frame's 1 s");
  expect(ErrorOf({good}, good), "time 1 s is not after the previous frame's 1 s");
  expect(ErrorOf({good}, h13), "2:1: a header is only allowed before the first frame");
  expect(ErrorOf({}, "time_s,current_0"), "1:1: expected the header 'time_s,current_0,");
  expect(ErrorOf({}, "!identify"), "1:1: '!identify' needs the new surface's name");
  expect(ErrorOf({}, "!identify two words"),
         "1:11: expected a surface name of 1..64 characters [A-Za-z0-9_-], found 'two words'");
  expect(ErrorOf({}, "!identify-end now"), "1:15: '!identify-end' takes no argument, found 'now'");
  expect(ErrorOf({}, "!reboot"),
         "1:1: unknown command '!reboot', expected '!identify <name>', '!identify-end' or '!identify-cancel'");
  expect(ErrorOf({}, "\x01\xff,0.1,0.1,0.1,4,1,1,1,1,1,0.2,0"),
         "1:1: field 1 'time_s': expected a finite time in seconds, found '\\x01\\xff'");
  // A refused line changes nothing: the time check still refers to the last good frame.
  WheelEnergyLineParser p;
  ASSERT_EQ(p.Parse(good), WheelEnergyLineKind::kFrame);
  ASSERT_EQ(p.Parse(Line(Frame(5.0), true).replace(0, 1, "x")), WheelEnergyLineKind::kError);
  EXPECT_EQ(p.Parse(Line(Frame(1.5), true)), WheelEnergyLineKind::kFrame);
  EXPECT_EQ(p.Parse("   "), WheelEnergyLineKind::kBlank);
  EXPECT_EQ(p.Parse("# x"), WheelEnergyLineKind::kComment);
  EXPECT_EQ(p.line_number(), 5u);
  // The file reader stops at the first bad line and names the file.
  try {
    ParseWheelEnergyCsv(good + "\n" + good + "\n", "rec.csv");
    ADD_FAILURE() << "accepted";
  } catch (const WheelEnergyCsvError& e) {
    EXPECT_NE(std::string(e.what()).find("rec.csv:2:1: field 1 'time_s'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseWheelEnergyCsv("# only\n", "empty.csv"), WheelEnergyCsvError);
}

}  // namespace
}  // namespace underfoot::io
