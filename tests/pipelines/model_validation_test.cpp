// Symmetry of train, save, load and export (issue 20): one validation function per model kind,
// exercised at the edges of every range. For every model trained at an edge, either training
// refuses it, or save writes it and load + export accept it; and what the loader refuses (the same
// payload written raw), save refuses too. Hostile counts are refused before any allocation.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/scratch_dir.hpp"
#include "underfoot/features/impact_pad_features.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/mcu_export.hpp"
#include "underfoot/pipelines/model_names.hpp"
#include "underfoot/pipelines/wheel_energy_core.hpp"

namespace underfoot::pipelines {
namespace {

namespace fs = std::filesystem;
using features::Descriptor;
using nlohmann::json;

fs::path Temp(const std::string& name) { return test_support::ScratchDir("underfoot_model_validation") / name; }

// The default simulated walk, short: a few strides per surface and trial.
const io::FootForceRecording& ShortWalk() {
  static const io::FootForceRecording rec = [] {
    SimulatedWalkPlan plan;
    plan.train_strides = 14;
    plan.test_strides = 3;
    return SimulateFootForceRecording(plan);
  }();
  return rec;
}

// The symmetry, for one model of `kind`: save and (load, export) agree.
template <class Save, class Load, class ToJson>
void ExpectSaveLoadExportAgree(const std::string& what, const std::string& kind, Save save, Load load, ToJson to_json,
                               bool export_it) {
  const fs::path saved = Temp(kind + ".model"), raw = Temp(kind + ".raw.model");
  fs::remove(saved);
  bool save_ok = true;
  std::string save_error;
  try {
    save(saved);
  } catch (const io::ModelFileError& e) {
    save_ok = false;
    save_error = e.what();
  }
  if (save_ok) {
    EXPECT_NO_THROW(load(saved)) << what;
    if (export_it) {
      try {
        ExportModelForMcu(saved, {});
      } catch (const std::exception& e) {
        ADD_FAILURE() << what << ": save wrote a model that export refuses: " << e.what();
      }
    }
  } else {
    EXPECT_FALSE(fs::exists(saved)) << what << ": a refused save left a file";
    // The same payload written without the check: the loader refuses it too.
    io::WriteModelFile(raw, kind, to_json());
    EXPECT_THROW(load(raw), io::ModelFileError) << what << ": save refused (" << save_error << ") what load accepts";
  }
}

TEST(ModelValidation, TrainOnOneSurfaceIsRefusedWithTheRecordingsTerms) {
  io::FootForceRecording one;
  one.classes = {ShortWalk().classes[0]};
  for (const auto& t : ShortWalk().trials)
    if (t.label == one.classes[0]) one.trials.push_back(t);
  const auto config = DefaultFootForceFeatures();
  const auto strides = ExtractFootForceStrides(one, config);
  try {
    TrainFootForceModel(strides, config, {Descriptor::kRms});
    FAIL() << "a one-surface model was trained";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs at least 2 surfaces, the recording has 1: '" + one.classes[0] + "'"),
              std::string::npos)
        << e.what();
  }
}

TEST(ModelValidation, FootForceAtTheEdgesOfEveryTrainOption) {
  const auto& rec = ShortWalk();
  struct Edge {
    std::size_t stride, window, points;
    features::FeetMode feet;
    core::SegmentationMode mode;
    bool quantise;
    std::uint32_t warmup;
  };
  using F = features::FeetMode;
  using S = core::SegmentationMode;
  // --stride-samples 4..1024, --window 0 (= M/2)..512, --points 2..64, --feet, --segmentation,
  // --quantise-8bit, --warmup-strides; --max-strides 0 / 1; every descriptor and the fused four.
  const std::vector<Edge> edges = {
      {76, 0, 20, F::kBoth, S::kContactOnset, false, 2},      {4, 0, 2, F::kLeft, S::kFixedCount, false, 0},
      {1024, 512, 64, F::kRight, S::kFixedCount, true, 0},    {512, 512, 64, F::kBoth, S::kFixedCount, true, 0},
      {76, 2, 2, F::kBoth, S::kContactOnset, true, 0},        {76, 76, 64, F::kLeft, S::kContactOnset, false, 0},
      {76, 0, 20, F::kBoth, S::kContactOnset, false, 100000},
  };
  const std::vector<std::vector<Descriptor>> descriptor_sets = {
      {Descriptor::kRms, Descriptor::kMav, Descriptor::kVar, Descriptor::kWaveformLength},
      {Descriptor::kCentredVariance}};
  int trained = 0;
  for (const auto& e : edges) {
    auto c = DefaultFootForceFeatures(e.stride);
    if (e.window != 0) c.window_length = e.window;
    c.points = e.points;
    c.feet = e.feet;
    c.segmenter.mode = e.mode;
    c.quantise_8bit = e.quantise;
    c.segmenter.warmup_strides = e.warmup;
    for (const auto& descs : descriptor_sets) {
      for (const std::size_t max : {std::size_t{0}, std::size_t{1}}) {
        const std::string what = fmt::format("M {} N {} d {} feet {} warmup {} max {}", e.stride, c.window_length,
                                             e.points, static_cast<int>(e.feet), e.warmup, max);
        FootForceModel m;
        try {
          m = TrainFootForceModel(ExtractFootForceStrides(rec, c), c, descs, max);
        } catch (const std::invalid_argument&) {
          continue;  // training refuses (a clear message): nothing is written
        }
        ++trained;
        ExpectSaveLoadExportAgree(
            what, kFootForceModelKind, [&](const fs::path& p) { SaveFootForceModel(p, m); },
            [](const fs::path& p) { LoadFootForceModel(p); }, [&] { return FootForceModelToJson(m); }, true);
      }
    }
  }
  EXPECT_GE(trained, 8);
}

TEST(ModelValidation, FootForceFieldsThatLoadRefusesSaveRefuses) {
  const auto config = DefaultFootForceFeatures();
  const FootForceModel good =
      TrainFootForceModel(ExtractFootForceStrides(ShortWalk(), config), config, {Descriptor::kRms, Descriptor::kMav});
  const auto check = [&](const std::string& what, auto edit, const std::string& expected) {
    FootForceModel m = good;
    edit(m);
    const fs::path p = Temp("edited.model");
    fs::remove(p);
    try {
      SaveFootForceModel(p, m);
      ADD_FAILURE() << what << ": saved";
    } catch (const io::ModelFileError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << what << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(p));
    if (what == "utf8") return;  // a JSON payload cannot hold it: no file can, so no loader sees it
    io::WriteModelFile(p, kFootForceModelKind, FootForceModelToJson(m));
    EXPECT_THROW(LoadFootForceModel(p), io::ModelFileError) << what;
  };
  check(
      "duplicate", [](FootForceModel& m) { m.classes[1] = m.classes[0]; }, "appears twice");
  check(
      "path", [](FootForceModel& m) { m.classes[0] = "../evil"; }, "field 'classes[0]'");
  check(
      "control", [](FootForceModel& m) { m.classes[0] = "a\nb"; }, "control character");
  check(
      "utf8", [](FootForceModel& m) { m.classes[0] = "caf\xc3"; }, "not valid UTF-8");
  check(
      "adc", [](FootForceModel& m) { m.features.adc_max = 1e300; }, "features.adc_max");
  check(
      "float",
      [](FootForceModel& m) {
        m.references[0] = [&] {
          models::train::LabelledSet s(m.dim(), m.classes.size());
          std::vector<double> row(m.dim(), 1e39);
          for (std::size_t c = 0; c < m.classes.size(); ++c) s.Add(row, static_cast<std::int32_t>(c));
          return s;
        }();
      },
      "not a finite 32-bit float");
  check(
      "descriptor twice", [](FootForceModel& m) { m.descriptors[1] = m.descriptors[0]; }, "appears twice");
  // A source path that is not UTF-8 does not stop the model from being written.
  FootForceModel m = good;
  m.training_source = "walk\xff.csv";
  EXPECT_NO_THROW(SaveFootForceModel(Temp("source.model"), m));
  EXPECT_EQ(LoadFootForceModel(Temp("source.model")).training_source, "walk?.csv");
}

TEST(ModelValidation, FootForcePayloadsThatAskForMoreAreRefused) {
  const auto config = DefaultFootForceFeatures();
  const auto m = TrainFootForceModel(ExtractFootForceStrides(ShortWalk(), config), config, {Descriptor::kRms});
  const auto refused = [&](json j, const std::string& expected) {
    try {
      FootForceModelFromJson(j, "x.model");
      ADD_FAILURE() << "accepted: " << expected;
    } catch (const io::ModelFileError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  json j = FootForceModelToJson(m);
  j["references"]["mav"] = j["references"]["rms"];
  refused(j, "does not name");
  j = FootForceModelToJson(m);
  j["recognizer"]["descriptors"] = json::array({"rms", "rms"});
  refused(j, "appears twice");
  j = FootForceModelToJson(m);
  j["features"]["segmenter"]["warmup_strides"] = 4294967298ULL;
  refused(j, "warmup_strides");
  j = FootForceModelToJson(m);
  j["features"]["window_length"] = 100000;
  refused(j, "window");
}

// ---- Classifier kinds: every kind at the edges of its parameters, and hostile counts.

std::vector<models::train::ModelSpec> EdgeSpecs() {
  using namespace models::train;  // NOLINT(google-build-using-namespace)
  std::vector<ModelSpec> specs;
  specs.push_back(RandomForestParams{.num_trees = 1, .max_depth = 1, .threads = 1});
  specs.push_back(RandomForestParams{.num_trees = 3, .max_depth = 0, .min_samples_leaf = 50, .threads = 1});
  specs.push_back(GaussianNbParams{.var_smoothing = 0.0});
  specs.push_back(KnnParams{.k = 1, .standardize = false});
  specs.push_back(KnnParams{.k = 64, .standardize = true});
  specs.push_back(KnnParams{.k = 3, .standardize = true, .precision = "float"});
  specs.push_back(KnnParams{.k = 2, .standardize = true, .references = "class_means"});
  specs.push_back(SvmParams{.C = 1e-6, .probability = false});
  specs.push_back(SvmParams{.C = 1e6, .gamma = 1e3, .probability = true});
  MlpParams mlp;
  mlp.hidden = {};
  mlp.epochs = 1;
  specs.push_back(mlp);
  mlp.hidden = {1};
  mlp.learning_rate = 1e6;
  specs.push_back(mlp);
  specs.push_back(LogisticRegressionParams{.C = 1e-9, .max_iter = 1});
  specs.push_back(DecisionTreeParams{.max_depth = 1});
  XgboostParams x;
  x.num_rounds = 1;
  x.max_depth = 1;
  x.nthread = 1;
  specs.push_back(x);
  return specs;
}

TEST(ModelValidation, EveryClassifierKindAtItsEdgesSavesWhatLoads) {
  // 3 features, 70 rows, classes 0..2 (class 3 without rows), one fit with a single trained class.
  const std::size_t rows = 70, dim = 3;
  std::vector<double> X(rows * dim);
  std::vector<std::int32_t> y(rows), y1(rows, 1);
  for (std::size_t r = 0; r < rows; ++r) {
    y[r] = static_cast<std::int32_t>(r % 3);
    for (std::size_t j = 0; j < dim; ++j) X[r * dim + j] = std::sin(static_cast<double>(r * 7 + j)) + y[r];
  }
  int fitted = 0;
  for (const auto& spec : EdgeSpecs()) {
    for (const bool one_class : {false, true}) {
      auto c = models::train::MakeClassifier(spec);
      try {
        c->Fit(X, rows, dim, one_class ? y1 : y, 4);
      } catch (const std::invalid_argument&) {
        continue;
      }
      ++fitted;
      const std::string what = fmt::format("{} {}", c->Kind(), models::train::ModelSpecParams(spec).dump());
      ExpectSaveLoadExportAgree(
          what, "classifier", [&](const fs::path& p) { io::SaveClassifier(p, *c); },
          [](const fs::path& p) { io::LoadClassifier(p); }, [&] { return c->ToJson(); },
          c->Kind() == "svm" && !one_class);
    }
  }
  EXPECT_GE(fitted, 20);
}

TEST(ModelValidation, ClassifierCountsAreBoundedBeforeAllocating) {
  const auto refused = [](json j, const std::string& expected) {
    try {
      io::ClassifierFromPayload(j, "hostile.model");
      ADD_FAILURE() << "accepted: " << j.dump();
    } catch (const io::ModelFileError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("hostile.model"), std::string::npos) << e.what();
    }
  };
  // kNN: rows x dim overflowed to 0 before (a wild read); now dim is bounded first.
  refused({{"type", "knn"},
           {"dim", 1ULL << 62},
           {"num_classes", 2},
           {"params", {{"k", 1}, {"standardize", false}, {"precision", "double"}, {"references", "rows"}}},
           {"labels", {0, 1}},
           {"features", json::array()},
           {"mean", json::array()},
           {"scale", json::array()}},
          "field 'dim'");
  // A choice that is none of its key's (a kNN's precision): refused, the choices named.
  refused({{"type", "knn"},
           {"dim", 1},
           {"num_classes", 2},
           {"params", {{"k", 1}, {"standardize", false}, {"precision", "quad"}, {"references", "rows"}}},
           {"labels", {0, 1}},
           {"features", {0.0, 1.0}},
           {"mean", json::array()},
           {"scale", json::array()}},
          "field 'precision' = \"quad\" is not one of double, float");
  // MLP: a hidden layer of 2^32 - 1 units (weights of 2^64 doubles) with no weights in the file.
  std::vector<double> X(20);
  std::vector<std::int32_t> y(10);
  for (std::size_t i = 0; i < 10; ++i)
    X[2 * i] = static_cast<double>(i), X[2 * i + 1] = 1.0, y[i] = static_cast<std::int32_t>(i % 2);
  models::train::MlpParams mp;
  mp.hidden = {2};
  mp.epochs = 1;
  auto mlp = models::train::MakeClassifier(mp);
  mlp->Fit(X, 10, 2, y, 2);
  json j = mlp->ToJson();
  j["params"]["hidden"] = {4294967295ULL};
  refused(j, "hidden[0]");
  j = mlp->ToJson();
  j["params"]["hidden"] = {65536};
  j["sizes"] = {2, 65536, 2};
  refused(j, "weights[0]' has");
  // Classes: a forest of 2^40 classes.
  auto rf = models::train::MakeClassifier(models::train::RandomForestParams{.num_trees = 1, .threads = 1});
  rf->Fit(X, 10, 2, y, 2);
  j = rf->ToJson();
  j["num_classes"] = 1ULL << 40;
  refused(j, "num_classes");
  // A fit of more classes than a model file takes is refused at save, not at the next load.
  auto nb = models::train::MakeClassifier(models::train::GaussianNbParams{});
  nb->Fit(X, 10, 2, y, models::train::kMaxClassifierClasses + 1);
  EXPECT_THROW(io::SaveClassifier(Temp("many.model"), *nb), io::ModelFileError);
}

// ---- Impact pad: a model over synthetic rows (the training path without the simulator).

ImpactPadDataset SyntheticImpacts(std::vector<std::string> classes) {
  ImpactPadDataset d;
  d.classes = std::move(classes);
  const std::size_t n = 60, dim = features::kImpactPadFeatureCount;
  for (std::size_t r = 0; r < n; ++r) {
    const auto label = static_cast<std::int32_t>(r % d.classes.size());
    for (std::size_t j = 0; j < dim; ++j) d.X.push_back(std::cos(static_cast<double>(r * 13 + j)) + label);
    d.y.push_back(label);
  }
  d.num_groups = 1;
  return d;
}

TEST(ModelValidation, ImpactPadTrainSaveLoadExportAgree) {
  ImpactPadTrainOptions o;
  o.model = models::train::RandomForestParams{.num_trees = 2, .threads = 1};
  const features::ImpactPadFeatureConfig f{};
  EXPECT_THROW(TrainImpactPadModel(SyntheticImpacts({"gravel"}), f, o), std::invalid_argument);
  EXPECT_THROW(TrainImpactPadModel(SyntheticImpacts({"gravel", "gravel"}), f, o), io::ModelFileError);
  EXPECT_THROW(TrainImpactPadModel(SyntheticImpacts({"gravel", "../etc"}), f, o), io::ModelFileError);
  for (const auto& spec :
       {models::train::ModelSpec{models::train::RandomForestParams{.num_trees = 1, .max_depth = 1, .threads = 1}},
        models::train::ModelSpec{models::train::KnnParams{.k = 1}}}) {
    o.model = spec;
    const auto m = TrainImpactPadModel(SyntheticImpacts({"gravel", "sand", "grass"}), f, o);
    ExpectSaveLoadExportAgree(
        "impact_pad", kImpactPadModelKind, [&](const fs::path& p) { SaveImpactPadModel(p, m); },
        [](const fs::path& p) { LoadImpactPadModel(p); }, [&] { return ImpactPadModelToJson(m); }, spec.index() == 0);
    ImpactPadModel bad = m;
    bad.classes[2] = "sand";
    ExpectSaveLoadExportAgree(
        "impact_pad duplicate", kImpactPadModelKind, [&](const fs::path& p) { SaveImpactPadModel(p, bad); },
        [](const fs::path& p) { LoadImpactPadModel(p); }, [&] { return ImpactPadModelToJson(bad); }, false);
    EXPECT_THROW(SaveImpactPadModel(Temp("dup.model"), bad), io::ModelFileError);
  }
}

// ---- The surface database: names and counts, at save and at load.

TEST(ModelValidation, SurfaceDatabaseSavesWhatLoads) {
  SurfaceDatabase db;
  SurfaceEntry e;
  e.name = "carpet";
  e.model.amplitude = {2.0, 0.1, 0.05};
  e.sigma = 0.2;
  db.surfaces.push_back(e);
  const fs::path p = Temp("db.model");
  EXPECT_NO_THROW(SaveSurfaceDatabase(p, db));
  EXPECT_EQ(LoadSurfaceDatabase(p), db);
  for (const std::string bad : {"../carpet", "carpet"}) {
    SurfaceDatabase d = db;
    e.name = bad;
    d.surfaces.push_back(e);
    EXPECT_THROW(SaveSurfaceDatabase(Temp("bad_db.model"), d), io::ModelFileError) << bad;
    io::WriteModelFile(Temp("bad_db.model"), kSurfaceDatabaseKind, ToJson(d));
    EXPECT_THROW(LoadSurfaceDatabase(Temp("bad_db.model")), io::ModelFileError) << bad;
  }
  SurfaceDatabase many;
  for (std::size_t i = 0; i <= kMaxSurfaceDatabaseSurfaces; ++i) {
    e.name = fmt::format("s{}", i);  // (not "s" + std::to_string: a GCC 12 -O3 -Wrestrict false positive)
    many.surfaces.push_back(e);
  }
  EXPECT_THROW(SaveSurfaceDatabase(Temp("many_db.model"), many), io::ModelFileError);
  io::WriteModelFile(Temp("many_db.model"), kSurfaceDatabaseKind, ToJson(many));
  EXPECT_THROW(LoadSurfaceDatabase(Temp("many_db.model")), io::ModelFileError);
}

TEST(ModelValidation, Utf8Check) {
  EXPECT_TRUE(IsValidUtf8("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("\xc3"));
  EXPECT_FALSE(IsValidUtf8("\xc0\xaf"));          // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xed\xa0\x80"));      // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xf4\x90\x80\x80"));  // beyond U+10FFFF
  EXPECT_EQ(ValidUtf8Text("a\xff"
                          "b\xc3\xa9"),
            "a?b\xc3\xa9");
}

}  // namespace
}  // namespace underfoot::pipelines
