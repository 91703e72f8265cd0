// train::XgboostClassifier (libxgboost 1.7 C API) against python xgboost 1.7.4 with the same
// parameters and nthread = 1 (tools/make_detector_fixture.py): margins and probabilities; in-place
// single-row prediction against DMatrix prediction; damaged boosters refused naming the field;
// the single-row latency of both prediction paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "detector_fixture.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/models/train/xgboost_model_check.hpp"

namespace underfoot::models::train {
namespace {

using detector_testing::Fixture;

XgboostParams ParamsOf(const nlohmann::json& cs) {
  XgboostParams p;
  p.num_rounds = cs.at("num_rounds").get<std::size_t>();
  p.max_depth = cs.at("max_depth").get<std::size_t>();
  p.eta = cs.at("eta").get<double>();
  p.subsample = cs.at("subsample").get<double>();
  p.colsample = cs.at("colsample").get<double>();
  p.min_child_weight = cs.at("min_child_weight").get<double>();
  p.lambda = cs.at("lambda").get<double>();
  p.seed = cs.at("seed").get<std::uint64_t>();
  p.nthread = 1;
  return p;
}

TEST(XgboostPythonParity, MarginsAndProbabilitiesMatch) {
  const auto& pj = Fixture().at("problem");
  const auto d = detector_testing::LoadData(pj);
  for (const auto& cs : pj.at("xgboost")) {
    SCOPED_TRACE(cs.at("num_rounds").dump() + " rounds, subsample " + cs.at("subsample").dump());
    XgboostClassifier c(ParamsOf(cs));
    c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
    double margin_diff = 0.0, proba_diff = 0.0;
    std::vector<float> margin(3);
    std::vector<double> p(3);
    for (std::size_t r = 0; r < d.TestRows(); ++r) {
      c.model().booster.Margins(d.TestRow(r), margin);
      c.PredictProba(d.TestRow(r), p);
      for (std::size_t k = 0; k < 3; ++k) {
        margin_diff =
            std::max(margin_diff, std::abs(static_cast<double>(margin[k]) - cs.at("margin")[r][k].get<double>()));
        proba_diff = std::max(proba_diff, std::abs(p[k] - cs.at("proba")[r][k].get<double>()));
      }
    }
    std::cout << "[ xgboost " << cs.at("num_rounds") << " rounds, subsample " << cs.at("subsample")
              << " ] vs python xgboost " << Fixture().at("xgboost_version").get<std::string>()
              << ": max margin difference " << underfoot::testing::Sci(margin_diff) << ", max probability difference "
              << underfoot::testing::Sci(proba_diff) << "\n";
    RecordProperty("margin_difference", underfoot::testing::Sci(margin_diff));
    RecordProperty("proba_difference", underfoot::testing::Sci(proba_diff));
    EXPECT_EQ(margin_diff, 0.0);  // the same library, the same float sums
    EXPECT_LE(proba_diff, 1e-6);  // python's softmax is in float, ours in double
  }
}

TEST(XgboostClassifier, InPlacePredictionEqualsDMatrixPredictionAndIsTimed) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 20});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const XgboostBooster& b = c.model().booster;
  const std::vector<float> batch = b.MarginsBatch(d.test_x, d.TestRows(), d.dim);
  std::vector<float> one(3);
  for (std::size_t r = 0; r < d.TestRows(); ++r) {
    b.Margins(d.TestRow(r), one);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(one[k], batch[r * 3 + k]) << r;
  }
  using Clock = std::chrono::steady_clock;
  constexpr std::size_t kLoops = 400;
  auto t0 = Clock::now();
  for (std::size_t i = 0; i < kLoops; ++i) b.Margins(d.TestRow(i % d.TestRows()), one);
  const double inplace_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kLoops;
  t0 = Clock::now();
  for (std::size_t i = 0; i < kLoops; ++i) (void)b.MarginsBatch(d.TestRow(i % d.TestRows()), 1, d.dim);
  const double dmatrix_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kLoops;
  std::cout << "[ xgboost ] single-row prediction (20 rounds x 3 trees): in-place " << inplace_us
            << " us, through a DMatrix per call " << dmatrix_us << " us\n";
  RecordProperty("inplace_us", std::to_string(inplace_us));
  RecordProperty("dmatrix_us", std::to_string(dmatrix_us));
}

TEST(XgboostClassifier, DamagedBoosterIsRefusedNamingTheField) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 3});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const nlohmann::json good = c.ToJson();
  ASSERT_NO_THROW(ClassifierFromJson(good));
  const auto error_of = [](const nlohmann::json& j) -> std::string {
    try {
      ClassifierFromJson(j);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  nlohmann::json j = good;
  j["booster"] = "not base64!";
  EXPECT_NE(error_of(j).find("field 'booster' is not a valid xgboost model: base64"), std::string::npos) << error_of(j);
  j = good;
  const std::string blob = good["booster"].get<std::string>();
  j["booster"] = blob.substr(0, blob.size() / 2 / 4 * 4);  // truncated
  EXPECT_NE(error_of(j).find("field 'booster' is not a valid xgboost model"), std::string::npos) << error_of(j);
  j = good;
  j["dim"] = 5;
  EXPECT_NE(error_of(j).find("field 'booster' has 6 features, field 'dim' says 5"), std::string::npos) << error_of(j);
  j = good;
  j["params"]["num_rounds"] = 4;
  EXPECT_NE(error_of(j).find("field 'booster' has 3 rounds, params.num_rounds says 4"), std::string::npos)
      << error_of(j);
  j = good;
  j["classes"] = {0, 1};
  EXPECT_NE(error_of(j).find("learner.learner_model_param.num_class: expected 2 (the trained classes)"),
            std::string::npos)
      << error_of(j);
  j = good;
  j["params"]["eta"] = 0.0;
  EXPECT_NE(error_of(j).find("params.eta = 0"), std::string::npos) << error_of(j);
}

// UBJSON (ubjson.org Draft 12) bytes written out by hand: an object with a string, an int16, a
// typed float32 array, a counted array, a float64, true/false/null and no-op padding.
TEST(Ubjson, ReadsHandWrittenBytes) {
  const std::vector<std::uint8_t> bytes = {
      '{',                                                                     //
      'i',  1,    's',  'S',  'i',  2,    'h',  'i',                           // "s": "hi"
      'i',  1,    'n',  'I',  0xFE, 0x0C,                                      // "n": int16 0xFE0C = -500
      'i',  1,    'f',  '[',  '$',  'd',  '#',  'i',  2,                       // "f": float32 [1.0, -2.5]
      0x3F, 0x80, 0x00, 0x00, 0xC0, 0x20, 0x00, 0x00,                          //
      'i',  1,    'a',  '[',  '#',  'U',  3,    'T',  'F',  'Z',               // "a": [true, false, null]
      'i',  1,    'd',  'D',  0x40, 0x09, 0x21, 0xFB, 0x54, 0x44, 0x2D, 0x18,  // "d": pi
      'N',                                                                     // no-op
      'i',  1,    'e',  '[',  ']',                                             // "e": []
      '}'};
  const nlohmann::json j = ReadUbjson(bytes);
  EXPECT_EQ(j, nlohmann::json::parse(
                   R"({"s": "hi", "n": -500, "f": [1.0, -2.5], "a": [true, false, null], "d": 3.141592653589793,
                                        "e": []})"));
}

TEST(Ubjson, RefusesLengthsBeyondTheEndDeepNestingAndTrailingBytes) {
  const auto error_of = [](std::vector<std::uint8_t> b) -> std::string {
    try {
      (void)ReadUbjson(b);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  // A string of 2^62 bytes in 10 bytes: refused before any allocation.
  EXPECT_EQ(error_of({'S', 'L', 0x40, 0, 0, 0, 0, 0, 0, 0}),
            "UBJSON byte 10: string length 4611686018427387904 is beyond the end (0 byte(s) left)");
  EXPECT_EQ(error_of({'[', '$', 'd', '#', 'l', 0, 0, 0, 3, 0, 0, 0, 0}),
            "UBJSON byte 9: container count 3 is beyond the end (4 byte(s) left)");
  EXPECT_EQ(error_of({'[', '#', 'I', 0x7F, 0xFF}),
            "UBJSON byte 5: container count 32767 is beyond the end (0 byte(s) left)");
  EXPECT_EQ(error_of({'[', '$', 'Z', '#', 'L', 0x7F, 0, 0, 0, 0, 0, 0, 0}),
            "UBJSON byte 3: container element type 'Z' is refused (no payload, or unknown)");
  EXPECT_EQ(error_of({'S', 'i', 0xFF}), "UBJSON byte 3: negative string length -1");
  EXPECT_EQ(error_of({'i', 1, 'i', 2}), "UBJSON byte 2: 2 trailing byte(s) after the document");
  EXPECT_EQ(error_of({'{', 'i', 1, 'k', 'T', 'i', 1, 'k', 'F', '}'}), "UBJSON byte 9: repeated key \"k\"");
  EXPECT_EQ(error_of({'q'}), "UBJSON byte 1: unknown marker 'q'");
  EXPECT_EQ(error_of({'['}), "UBJSON byte 1: truncated, expected an array element or ']'");
  std::vector<std::uint8_t> deep(17, '[');
  deep.insert(deep.end(), 17, ']');
  EXPECT_EQ(error_of(deep), "UBJSON byte 17: nested deeper than 16 containers");
  deep.erase(deep.begin());
  deep.pop_back();
  EXPECT_EQ(error_of(deep), "");
}

// Whether two JSON documents hold the same structure, keys and integers, and numbers that are
// equal as float32 (xgboost's JSON text prints its float32 values in shortest form).
bool SameAsFloat32(const nlohmann::json& a, const nlohmann::json& b, std::string& where) {
  if (a.is_number_float() || b.is_number_float()) {
    if (!a.is_number() || !b.is_number() || static_cast<float>(a.get<double>()) != static_cast<float>(b.get<double>()))
      return false;
    return true;
  }
  if (a.type() != b.type() && !(a.is_number_integer() && b.is_number_integer())) return false;
  if (a.is_object()) {
    if (a.size() != b.size()) return false;
    for (const auto& [k, v] : a.items()) {
      if (!b.contains(k) || !SameAsFloat32(v, b.at(k), where)) return where = k + "." + where, false;
    }
    return true;
  }
  if (a.is_array()) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!SameAsFloat32(a[i], b[i], where)) return where = "[" + std::to_string(i) + "]" + where, false;
    }
    return true;
  }
  return a == b;
}

// The reader is faithful: a trained model's UBJSON bytes read by it equal what libxgboost itself
// writes as JSON text for the same model (numbers compared as float32).
TEST(XgboostModelCheck, ReaderAgreesWithXgboostsOwnJson) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 4, .max_depth = 3});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const nlohmann::json model = ReadUbjson(c.model().ubj);
  ASSERT_NO_THROW(CheckXgboostModel(model, 3));
  EXPECT_EQ(model.at("learner").at("gradient_booster").at("model").at("trees").size(), 12U);
  const nlohmann::json reference = nlohmann::json::parse(c.model().booster.SaveJson());
  std::string where;
  EXPECT_TRUE(SameAsFloat32(model, reference, where)) << "differs at " << where;
}

// The position of the value after the first key `key` in xgboost's UBJSON (a key is 'L', an
// int64 big-endian length, then its bytes).
std::size_t AfterKey(const std::vector<std::uint8_t>& b, const std::string& key) {
  std::string pattern = "L";
  for (int i = 7; i >= 0; --i) pattern += static_cast<char>((key.size() >> (8 * i)) & 0xFF);
  pattern += key;
  const std::string text(b.begin(), b.end());
  const auto at = text.find(pattern);
  if (at == std::string::npos) throw std::logic_error("key " + key + " not found");
  return at + pattern.size();
}

// Overwrites element i of the typed array ('[', '$', type, '#', 'L', 8 bytes) after `key`.
void PatchTyped(std::vector<std::uint8_t>& b, const std::string& key, std::size_t i, std::uint32_t value) {
  std::size_t p = AfterKey(b, key);
  if (b[p] != '[' || b[p + 1] != '$' || b[p + 3] != '#' || b[p + 4] != 'L')
    throw std::logic_error(key + " is not a typed array");
  const std::size_t size = b[p + 2] == 'l' || b[p + 2] == 'd' ? 4 : 1;
  p += 13 + i * size;
  for (std::size_t k = 0; k < size; ++k) b[p + k] = static_cast<std::uint8_t>(value >> (8 * (size - 1 - k)));
}

// What the CRC-32 of a model file cannot stop once it is recomputed: models crafted to make
// libxgboost read out of bounds or loop are refused by the check, naming the field.
TEST(XgboostModelCheck, CraftedTreesAreRefusedNamingTheField) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 2, .max_depth = 2});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const std::vector<std::uint8_t> good = c.model().ubj;
  const std::string t0 = "learner.gradient_booster.model.trees[0]";
  const auto error_of = [](const std::vector<std::uint8_t>& m) -> std::string {
    try {
      (void)XgboostBooster::Load(m, 3);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of(good), "");
  std::vector<std::uint8_t> m = good;
  PatchTyped(m, "left_children", 0, 1000);  // out of the node arrays
  EXPECT_NE(error_of(m).find(t0 + ".left_children[0]: 1000 is out of range [-1, "), std::string::npos) << error_of(m);
  m = good;
  PatchTyped(m, "left_children", 0, 0);  // a cycle through the root
  EXPECT_NE(error_of(m).find(t0 + ".left_children[0]: node 0 is reached twice"), std::string::npos) << error_of(m);
  m = good;
  PatchTyped(m, "split_indices", 0, 50);
  EXPECT_NE(error_of(m).find(t0 + ".split_indices[0]: feature 50 of a model with 6 features"), std::string::npos)
      << error_of(m);
  m = good;
  PatchTyped(m, "split_type", 0, 1);
  EXPECT_NE(error_of(m).find(t0 + ".split_type[0]: 1 is out of range [0, 0]"), std::string::npos) << error_of(m);
  m = good;
  PatchTyped(m, "split_conditions", 0, 0x7FC00000U);  // NaN
  EXPECT_NE(error_of(m).find(t0 + ".split_conditions[0]: not a finite number"), std::string::npos) << error_of(m);
  m = good;
  const std::size_t info = AfterKey(m, "tree_info");  // '[', '#', 'L', 8 bytes, then 'i' v per tree
  ASSERT_EQ(m[info + 11 + 2], 'i');
  m[info + 11 + 3] = 7;
  EXPECT_NE(error_of(m).find("learner.gradient_booster.model.tree_info[1]: expected an output in 0..2, found 7"),
            std::string::npos)
      << error_of(m);
  m = good;
  const std::string objective = "multi:softprob";
  const auto at = std::search(m.begin(), m.end(), objective.begin(), objective.end());
  ASSERT_NE(at, m.end());
  at[13] = 'x';  // -> "multi:softprox"
  EXPECT_NE(error_of(m).find("learner.objective.name: expected \"multi:softprob\", found \"multi:softprox\""),
            std::string::npos)
      << error_of(m);
}

// Every byte of a trained model's UBJSON bytes complemented or with its low or high bit flipped,
// and every truncation: each copy is refused with std::runtime_error, or it loads and predicts
// finite margins. Under ASan (the asan preset runs this too) any out-of-bounds read would fail.
TEST(XgboostModelCheck, EveryDamagedByteIsRefusedOrHarmless) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 1, .max_depth = 2});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const std::vector<std::uint8_t> ubj = c.model().ubj;
  std::size_t refused = 0, loaded = 0;
  std::vector<float> out(3);
  const auto attempt = [&](const std::vector<std::uint8_t>& bytes) {
    try {
      const XgboostBooster b = XgboostBooster::Load(bytes, 3);
      b.Margins(d.TestRow(0), out);
      for (const float v : out) ASSERT_TRUE(std::isfinite(v));
      ++loaded;
    } catch (const std::runtime_error&) {
      ++refused;
    }
  };
  for (std::size_t i = 0; i < ubj.size(); ++i) {
    for (const unsigned flip : {0xFFU, 0x01U, 0x80U}) {
      std::vector<std::uint8_t> bytes = ubj;
      bytes[i] = static_cast<std::uint8_t>(bytes[i] ^ flip);
      attempt(bytes);
    }
  }
  for (std::size_t n = 0; n < ubj.size(); ++n) {
    const std::size_t before = refused;
    attempt(std::vector<std::uint8_t>(ubj.begin(), ubj.begin() + static_cast<std::ptrdiff_t>(n)));
    ASSERT_EQ(refused, before + 1) << "truncated to " << n << " bytes was accepted";
  }
  std::cout << "[ xgboost ] " << ubj.size() << " bytes: " << refused << " damaged copies refused, " << loaded
            << " loaded (a changed number or name xgboost accepts)\n";
  EXPECT_GT(refused, ubj.size());  // most damage is structural
}

TEST(XgboostClassifier, Base64RoundTrips) {
  for (std::size_t n = 0; n < 10; ++n) {
    std::vector<std::uint8_t> bytes;  // push_back: GCC 12 -O3 misreads an indexed fill of size 0
    for (std::size_t i = 0; i < n; ++i) bytes.push_back(static_cast<std::uint8_t>(251 * i + 7));
    EXPECT_EQ(Base64Decode(Base64Encode(bytes)), bytes) << n;
  }
  EXPECT_EQ(Base64Encode(std::vector<std::uint8_t>{'M', 'a'}), "TWE=");
  EXPECT_THROW(Base64Decode("TWE"), std::invalid_argument);
  EXPECT_THROW(Base64Decode("T=E="), std::invalid_argument);
}

TEST(XgboostClassifier, ParametersAreCheckedNamingTheField) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<std::int32_t> y{0, 1, 0, 1};
  const auto error_of = [&](const XgboostParams& p) -> std::string {
    try {
      XgboostClassifier(p).Fit(x, 4, 1, y, 2);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of({.num_rounds = 0}).find("params.num_rounds = 0"), std::string::npos);
  EXPECT_NE(error_of({.eta = 1.5}).find("params.eta = 1.5 must be in (0, 1]"), std::string::npos);
  EXPECT_NE(error_of({.subsample = 0.0}).find("params.subsample"), std::string::npos);
  EXPECT_NE(error_of({.colsample = 2.0}).find("params.colsample"), std::string::npos);
  EXPECT_NE(error_of({.lambda = -1.0}).find("params.lambda"), std::string::npos);
  EXPECT_NE(error_of({.nthread = 0}).find("params.nthread"), std::string::npos);
  EXPECT_NE(error_of({.tree_method = "gpu_hist"}).find("params.tree_method = \"gpu_hist\""), std::string::npos);
}

}  // namespace
}  // namespace underfoot::models::train
