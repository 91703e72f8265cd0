// Recipe parsing: every key checked, errors naming file, line and key; expressions.
#include "underfoot/pipelines/recipe.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <typeinfo>

#include "underfoot/core/random.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/block_config.hpp"

namespace underfoot::pipelines {
namespace {

// A small valid recipe; tests replace one line at a time.
const char* const kBase = R"toml(recipe_version = 1
name = "t"
[dataset]
label = "folder"
classes = ["A", "B"]
[streams.w]
file = "w_{run}.csv"
time_column = "time"
channels = ["c", "v"]
rate_hz = "measure"
[streams.i]
file = "i_{run}.csv"
time_column = "t"
channels = ["ax"]
required = false
[clock]
rate_hz = 10
[derived]
p = "c * v"
q = "p / max(abs(v), 0.5)"
[windows]
length_s = 1.0
hop_s = 0.5
[[features]]
channels = ["c", "p"]
stats = ["mean", "std"]
[[features]]
channels = ["ax"]
bands_hz = [[0, 2], [2, 5]]
nfft = 16
[[features]]
correlations = [["c", "ax"]]
[model]
type = "random_forest"
num_trees = 7
[evaluation]
partition_s = 2.0
)toml";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  return text;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseRecipe(text, "r.toml");
  } catch (const RecipeError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Recipe, ParsesTheBaseRecipe) {
  const Recipe r = ParseRecipe(kBase, "r.toml");
  EXPECT_EQ(r.classes, (std::vector<std::string>{"A", "B"}));
  ASSERT_EQ(r.streams.size(), 2U);
  EXPECT_FALSE(r.streams[0].rate_hz.has_value());
  EXPECT_TRUE(r.streams[0].required);
  EXPECT_FALSE(r.streams[1].required);
  EXPECT_EQ(r.channel_names, (std::vector<std::string>{"c", "v", "ax", "p", "q"}));
  EXPECT_EQ(r.channel_streams, (std::vector<std::uint32_t>{1, 1, 2, 1, 1}));
  EXPECT_EQ(r.window_samples, 10U);
  EXPECT_EQ(r.hop_samples, 5U);
  EXPECT_EQ(r.partition_samples, 20U);
  EXPECT_EQ(r.RequiredStreams(), 1U);
  EXPECT_EQ(r.AllStreams(), 3U);
  ASSERT_EQ(r.features.size(), 3U);
  EXPECT_EQ(r.features[1].kind, FeatureBlock::Kind::kBands);
  EXPECT_EQ(r.features[2].pairs.front(), std::make_pair(std::size_t{0}, std::size_t{2}));
  EXPECT_EQ(std::get<models::train::RandomForestParams>(r.model).num_trees, 7U);
  EXPECT_EQ(r.evaluation.folds, 5U);
}

TEST(Recipe, SvmModelKeys) {
  const Recipe r = ParseRecipe(Replace(kBase, "type = \"random_forest\"\nnum_trees = 7",
                                       "type = \"svm\"\nC = 10\ngamma = 0.25\nstandardize = false"),
                               "r.toml");
  const auto& svm = std::get<models::train::SvmParams>(r.model);
  EXPECT_EQ(svm.C, 10.0);
  EXPECT_EQ(svm.gamma, 0.25);
  EXPECT_FALSE(svm.standardize);
  EXPECT_TRUE(svm.probability);
  const Recipe d = ParseRecipe(Replace(kBase, "type = \"random_forest\"\nnum_trees = 7", "type = \"svm\""), "r.toml");
  EXPECT_EQ(std::get<models::train::SvmParams>(d.model), models::train::SvmParams{});
  const auto svm_recipe = [](const std::string& keys) {
    return Replace(kBase, "type = \"random_forest\"\nnum_trees = 7", "type = \"svm\"\n" + keys);
  };
  EXPECT_NE(ErrorOf(svm_recipe("C = 0")).find("model.C: 0 is out of range (0, "), std::string::npos)
      << ErrorOf(svm_recipe("C = 0"));
  EXPECT_NE(ErrorOf(svm_recipe("gamma = -1")).find("model.gamma: -1 is out of range"), std::string::npos);
  EXPECT_NE(ErrorOf(svm_recipe("num_trees = 7")).find("model.num_trees: unknown key"), std::string::npos);
}

// A model's parameters are declared once (DescribeModel): every field the model file's "params"
// stores is a key of the recipe's [model] table, each one read (a value moved off its default comes
// back), and the key list of `underfoot recipes --keys TYPE` names the same keys.
TEST(Recipe, EveryModelParameterIsARecipeKey) {
  for (const auto kind : models::train::kClassifierKinds) {
    SCOPED_TRACE(std::string(kind));
    const auto spec = models::train::DefaultModelSpec(kind);
    ASSERT_TRUE(spec.has_value());
    nlohmann::json moved = models::train::ModelSpecParams(*spec);
    ASSERT_FALSE(moved.empty());
    std::string table = fmt::format("type = \"{}\"\n", kind);
    for (auto& [key, value] : moved.items()) {
      if (value.is_boolean()) {
        value = !value.get<bool>();
      } else if (value.is_number_integer()) {
        value = value.get<std::uint64_t>() + 1;
      } else if (value.is_number()) {
        value = value.get<double>() == 0.0 ? 0.5 : value.get<double>() / 2;
      } else if (value.is_string()) {
        // Another of the key's choices (xgboost's tree_method, knn_vote's vote_by, a kNN's precision and references).
        const std::string v = value.get<std::string>();
        if (key == "tree_method") {
          value = v == "exact" ? "hist" : "exact";
        } else if (key == "vote_by") {
          value = v == "channel" ? "descriptor" : "channel";
        } else if (key == "references") {
          value = v == "rows" ? "class_means" : "rows";
        } else {
          ASSERT_EQ(key, "precision");
          value = v == "float" ? "double" : "float";
        }
      } else {
        ASSERT_TRUE(value.is_array()) << key;
        value = nlohmann::json::array({8});
      }
      table += fmt::format("{} = {}\n", key, value.dump());
    }
    const auto parsed = ParseModelTable(table, "m.toml");
    EXPECT_EQ(parsed.index(), spec->index());
    EXPECT_EQ(models::train::ModelSpecParams(parsed), moved) << table;

    struct ModelBlock {
      models::train::ModelSpec spec;
      void Describe(ConfigVisitor& v) { models::train::DescribeModel(spec, v); }
    } block{*spec};
    std::vector<std::string> listed, stored;
    for (const auto& k : KeyLister::Of(block)) listed.push_back(k.key);
    for (const auto& [key, value] : moved.items()) stored.push_back(key);
    std::sort(listed.begin(), listed.end());
    EXPECT_EQ(listed, stored);
  }
  EXPECT_NE(ErrorOf(Replace(kBase, "num_trees = 7", "num_trees = 7\nmax_bins = 70000"))
                .find("model.max_bins: 70000 is out of range [0, 65536]"),
            std::string::npos);
  const auto e = ErrorOf(Replace(kBase, "num_trees = 7", "num_trees = 7\ntrees = 3"));
  EXPECT_NE(e.find("model.trees: unknown key (known here: type, num_trees, max_depth"), std::string::npos) << e;
}

// [segments]: strides and contacts on a key channel, in clock samples; fixed windows by default.
TEST(Recipe, SegmentsAreWindowsStridesOrContacts) {
  const Recipe w = ParseRecipe(kBase, "r.toml");
  EXPECT_TRUE(w.segments.windows());
  EXPECT_EQ(w.segments.config.windows.length, 10U);
  EXPECT_EQ(w.segments.config.windows.hop, 5U);
  const std::string windows = "[windows]\nlength_s = 1.0\nhop_s = 0.5\n";
  const auto with = [&](const std::string& segments) { return Replace(kBase, windows, segments); };
  const Recipe s = ParseRecipe(
      with("[segments]\ntype = \"strides\"\nchannel = \"p\"\non = 2\noff = 1\nmin_s = 0.5\nmax_s = 1.5\nwarmup = 1\n"),
      "r.toml");
  EXPECT_EQ(SegmentsName(s), "strides");
  EXPECT_EQ(s.channel_names[s.segments.key], "p");
  EXPECT_EQ(s.segments.config.strides.min_stride_samples, 5U);
  EXPECT_EQ(s.segments.config.strides.max_stride_samples, 15U);
  EXPECT_EQ(s.segments.config.strides.warmup_strides, 1U);
  EXPECT_EQ(s.segments.config.strides.steady_tolerance, 0.15);
  EXPECT_EQ(s.window_samples, 15U);  // the longest segment sizes every buffer
  EXPECT_EQ(s.hop_samples, 0U);
  const std::string contacts =
      "[segments]\ntype = \"contacts\"\nchannel = \"c\"\non = 2\noff = 1\nmin_s = 0.2\nmax_s = 0.6\nmargin_s = 0.2\n";
  const Recipe c = ParseRecipe(with(contacts), "r.toml");
  EXPECT_EQ(SegmentsName(c), "contacts");
  EXPECT_EQ(c.segments.config.contacts.margin_samples, 2U);
  EXPECT_EQ(c.window_samples, 10U);  // 6 + 2 x 2
  EXPECT_NE(ErrorOf(with(contacts + windows)).find("windows: is for fixed windows; segments.type = \"contacts\""),
            std::string::npos)
      << ErrorOf(with(contacts + windows));
  EXPECT_NE(ErrorOf(Replace(with(contacts), "channel = \"c\"", "channel = \"cc\""))
                .find("segments.channel: \"cc\" is not a channel"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(Replace(with(contacts), "channel = \"c\"", "channel = \"ax\"")).find("\"ax\" needs an optional stream"),
      std::string::npos);
  EXPECT_NE(ErrorOf(Replace(with(contacts), "off = 1", "off = 2")).find("segments.off: 2 must be below segments.on"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(with(contacts), "min_s = 0.2", "min_s = 0.8"))
                .find("segments.max_s: 0.6 s must not be below segments.min_s (0.8 s)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(with(contacts), "margin_s = 0.2", "warmup = 2")).find("segments.warmup: unknown key"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(with(contacts), "\"contacts\"", "\"steps\""))
                .find("\"steps\" is not one of: windows, strides, contacts"),
            std::string::npos);
  // The partition must hold the longest segment.
  EXPECT_NE(ErrorOf(Replace(with(contacts), "partition_s = 2.0", "partition_s = 0.5")).find("evaluation.partition_s"),
            std::string::npos);
  // Descriptor curves inside each segment: channels x descriptors x points features.
  const std::string curves =
      "[[features]]\nchannels = [\"c\", \"p\"]\ncurves = [\"rms\", \"wl\"]\nwindow_s = 0.3\npoints = 4\n";
  const Recipe k = ParseRecipe(Replace(with(contacts), "[model]", curves + "[model]"), "r.toml");
  ASSERT_EQ(k.features.back().kind, FeatureBlock::Kind::kCurves);
  EXPECT_EQ(k.features.back().curve_window, 3U);
  EXPECT_EQ(k.features.back().curve_points, 4U);
  EXPECT_EQ(k.features.back().curves,
            (std::vector<features::Descriptor>{features::Descriptor::kRms, features::Descriptor::kWaveformLength}));
  EXPECT_NE(ErrorOf(Replace(with(contacts), "[model]", Replace(curves, "\"wl\"", "\"wave\"") + "[model]"))
                .find("curves[1]: unknown curve descriptor \"wave\" (known: rms, mav, var, wl, var_centred)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(with(contacts), "[model]", Replace(curves, "window_s = 0.3", "window_s = 2.0") + "[model]"))
                .find(".window_s: 2 s is 20 clock samples at 10 Hz; at most 10 are allowed"),
            std::string::npos)
      << ErrorOf(Replace(with(contacts), "[model]", Replace(curves, "window_s = 0.3", "window_s = 2.0") + "[model]"));
  EXPECT_NE(ErrorOf(Replace(with(contacts), "[model]", Replace(curves, "points = 4", "points = 1") + "[model]"))
                .find(".points: 1 is out of range [2, 1024]"),
            std::string::npos);
  // Fixed windows still need [windows].
  EXPECT_NE(ErrorOf(with("[segments]\ntype = \"windows\"\n")).find("windows"), std::string::npos);
}
TEST(Recipe, UnknownKeyNamesLineAndKey) {
  const auto e = ErrorOf(Replace(kBase, "hop_s = 0.5", "hop_s = 0.5\nhopp_s = 1"));
  EXPECT_NE(e.find("r.toml:24: windows.hopp_s: unknown key"), std::string::npos) << e;
}

TEST(Recipe, ABagStreamNamesItsTopicAndAFieldPerChannel) {
  const std::string bag = Replace(kBase, "file = \"w_{run}.csv\"\ntime_column = \"time\"\nchannels = [\"c\", \"v\"]",
                                  "bag = \"{run}.bag\"\ntopic = \"/joints\"\nstamp = \"receive\"\n"
                                  "channels = [\"c\", \"v\"]\nfields = { c = \"effort.left\", v = \"velocity.left\" }");
  const Recipe r = ParseRecipe(bag, "r.toml");
  ASSERT_TRUE(r.streams[0].IsBag());
  EXPECT_EQ(r.streams[0].file_pattern, "{run}.bag");
  EXPECT_EQ(r.streams[0].topic, "/joints");
  EXPECT_FALSE(r.streams[0].stamp_from_header);
  EXPECT_EQ(r.streams[0].fields, (std::vector<std::string>{"effort.left", "velocity.left"}));
  EXPECT_EQ(r.streams[0].time_column, "time");  // live lines: time,c,v
  EXPECT_FALSE(r.streams[1].IsBag());

  const auto missing = ErrorOf(Replace(bag, ", v = \"velocity.left\" ", " "));
  EXPECT_NE(missing.find("streams.w.fields.v: missing: every channel needs the message field"), std::string::npos)
      << missing;
  const auto extra = ErrorOf(Replace(bag, "v = \"velocity.left\" ", "v = \"velocity.left\", x = \"effort.right\" "));
  EXPECT_NE(extra.find("streams.w.fields.x: is not a channel of the stream (channels: c, v)"), std::string::npos)
      << extra;
  const auto both = ErrorOf(Replace(bag, "topic = ", "time_column = \"t\"\ntopic = "));
  EXPECT_NE(both.find("streams.w.time_column: is a key of a CSV stream"), std::string::npos) << both;
  const auto csv_topic = ErrorOf(Replace(kBase, "time_column = \"t\"", "time_column = \"t\"\ntopic = \"/imu\""));
  EXPECT_NE(csv_topic.find("streams.i.topic: is a key of a bag stream"), std::string::npos) << csv_topic;
  const auto stamp = ErrorOf(Replace(bag, "stamp = \"receive\"", "stamp = \"arrival\""));
  EXPECT_NE(stamp.find("streams.w.stamp"), std::string::npos) << stamp;
}

TEST(Recipe, UnknownDescriptorNamesTheKnownOnes) {
  const auto e = ErrorOf(Replace(kBase, "stats = [\"mean\", \"std\"]", "stats = [\"mean\", \"medain\"]"));
  EXPECT_NE(e.find("r.toml:26: features[0].stats[1]: unknown descriptor \"medain\""), std::string::npos) << e;
  EXPECT_NE(e.find("hjorth_mobility"), std::string::npos) << e;
}

TEST(Recipe, ImpossibleRatesAndWindowsAreRefused) {
  EXPECT_NE(
      ErrorOf(Replace(kBase, "rate_hz = 10", "rate_hz = -3")).find("r.toml:17: clock.rate_hz: -3 is out of range"),
      std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "rate_hz = \"measure\"", "rate_hz = 0")).find("streams.w.rate_hz"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(Replace(kBase, "rate_hz = \"measure\"", "rate_hz = \"guess\"")).find("\"guess\" is not one of: measure"),
      std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = 1.05"))
                .find("windows.length_s: 1.05 s is not a whole number"),
            std::string::npos);
  // A stated stream rate that leaves fewer than 2 samples in a window.
  EXPECT_NE(ErrorOf(Replace(kBase, "rate_hz = \"measure\"", "rate_hz = 1.5")).find("fewer than 2 samples of stream w"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "nfft = 16", "nfft = 12")).find("features[1].nfft: 12 must be a power of two"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "[[0, 2], [2, 5]]", "[[0, 2], [2, 6]]"))
                .find("features[1].bands_hz[1]: 6 is out of range"),
            std::string::npos);
}

TEST(Recipe, ExpressionErrorsNameTheColumn) {
  auto e = ErrorOf(Replace(kBase, "q = \"p / max(abs(v), 0.5)\"", "q = \"p / mux(v, 1)\""));
  EXPECT_NE(e.find("r.toml:20: derived.q: column 5 of \"p / mux(v, 1)\": unknown function 'mux'"), std::string::npos)
      << e;
  e = ErrorOf(Replace(kBase, "q = \"p / max(abs(v), 0.5)\"", "q = \"p * zz\""));
  EXPECT_NE(e.find("unknown channel 'zz'"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "q = \"p / max(abs(v), 0.5)\"", "q = \"(p + 1\""));
  EXPECT_NE(e.find("expected ')'"), std::string::npos) << e;
}

TEST(Recipe, UnknownChannelInFeaturesAndDuplicates) {
  EXPECT_NE(
      ErrorOf(Replace(kBase, "channels = [\"c\", \"p\"]", "channels = [\"c\", \"pp\"]")).find("unknown channel \"pp\""),
      std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "channels = [\"ax\"]\nrequired", "channels = [\"c\"]\nrequired"))
                .find("already a channel"),
            std::string::npos);
}

TEST(Recipe, NewerVersionAndSyntaxErrors) {
  EXPECT_NE(
      ErrorOf(Replace(kBase, "recipe_version = 1", "recipe_version = 2")).find("newer than this build understands"),
      std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "name = \"t\"", "name = \"t")).find("r.toml:2: TOML syntax"), std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "name = \"t\"", "name = \"../x\"")).find("r.toml:2: name: must be letters"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kBase, "type = \"random_forest\"", "type = \"boosting\""))
                .find("model.type: \"boosting\" is not one of"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(Replace(kBase, "num_trees = 7", "num_trees = 7\nmax_depht = 3")).find("model.max_depht: unknown key"),
      std::string::npos);
}

TEST(Recipe, FileNameLabelsProtocolsAndReference) {
  // label = "file_name" needs {class} in every stream pattern, and only then.
  auto e = ErrorOf(Replace(kBase, "label = \"folder\"", "label = \"file_name\""));
  EXPECT_NE(e.find("r.toml:7: streams.w.file: needs {class}"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "file = \"w_{run}.csv\"", "file = \"{class}_w_{run}.csv\""));
  EXPECT_NE(e.find("contains {class}, which needs dataset.label = \"file_name\""), std::string::npos) << e;
  const std::string by_name = Replace(Replace(Replace(kBase, "label = \"folder\"", "label = \"file_name\""),
                                              "file = \"w_{run}.csv\"", "file = \"{class}_w_{run}.csv\""),
                                      "file = \"i_{run}.csv\"", "file = \"{class}_i_{run}.csv\"");
  const Recipe r = ParseRecipe(by_name, "r.toml");
  EXPECT_EQ(r.label, LabelSource::kFileName);
  EXPECT_TRUE(r.evaluation.protocol_a && r.evaluation.protocol_b);
  const Recipe only_a = ParseRecipe(
      Replace(kBase, "partition_s = 2.0", "partition_s = 2.0\nprotocols = [\"a\"]\nreference = \"x\""), "r.toml");
  EXPECT_TRUE(only_a.evaluation.protocol_a);
  EXPECT_FALSE(only_a.evaluation.protocol_b);
  EXPECT_EQ(only_a.evaluation.reference, "x");
  e = ErrorOf(Replace(kBase, "partition_s = 2.0", "partition_s = 2.0\nprotocols = [\"a\", \"c\"]"));
  EXPECT_NE(e.find("evaluation.protocols[1]: \"c\" is not a protocol"), std::string::npos) << e;
}

TEST(Recipe, DamagedRecipesGiveARecipeErrorNeverAnotherFailure) {
  // 3000 seeded mutations of a valid recipe (bytes replaced, deleted, duplicated): each parses or
  // is refused with a RecipeError naming a place; nothing else may escape (no crash under ASan).
  core::SplitMix64 rng(77);
  const std::string base = kBase;
  const std::string alphabet = "=[]\"{},.#-+0123456789abcxyz_\n \t\x01\xff";
  std::size_t refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string t = base;
    const std::size_t edits = 1 + rng.UniformIndex(4);
    for (std::size_t e = 0; e < edits && !t.empty(); ++e) {
      const std::size_t at = rng.UniformIndex(t.size());
      switch (rng.UniformIndex(3)) {
        case 0:
          t[at] = alphabet[rng.UniformIndex(alphabet.size())];
          break;
        case 1:
          t.erase(at, 1 + rng.UniformIndex(8));
          break;
        default:
          t.insert(at, t.substr(rng.UniformIndex(t.size()), 1 + rng.UniformIndex(12)));
          break;
      }
    }
    try {
      ParseRecipe(t, "m.toml");
    } catch (const RecipeError& e) {
      ++refused;
      ASSERT_EQ(std::string(e.what()).rfind("m.toml:", 0), 0U) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "mutation " << trial << " escaped as " << typeid(e).name() << ": " << e.what() << "\n" << t;
    }
  }
  EXPECT_GT(refused, 1500U);  // most damage is caught; some mutations only touch comments or values
}

// A sealed real recipe loads; every byte complemented or bit-flipped (9 damaged copies per byte)
// and every truncation is refused with a RecipeError naming the file.
TEST(Recipe, EveryDamagedByteOfASealedRecipeIsRefused) {
  const std::string sealed = SealRecipe(kBase);
  EXPECT_EQ(sealed.rfind("# underfoot-checksum: crc32=", 0), 0U);
  EXPECT_NO_THROW((void)ParseRecipe(sealed, "r.toml"));
  EXPECT_EQ(SealRecipe(sealed), sealed);  // sealing again changes nothing
  const auto refused = [](const std::string& t, std::string& why) {
    try {
      (void)ParseRecipe(t, "r.toml");
    } catch (const RecipeError& e) {
      why = e.what();
      return why.rfind("r.toml", 0) == 0;
    }
    return false;
  };
  std::string why;
  for (std::size_t i = 0; i < sealed.size(); ++i) {
    for (const unsigned flip : {0xFFU, 0x01U, 0x02U, 0x04U, 0x08U, 0x10U, 0x20U, 0x40U, 0x80U}) {
      std::string d = sealed;
      d[i] = static_cast<char>(static_cast<unsigned char>(d[i]) ^ flip);
      ASSERT_TRUE(refused(d, why)) << "byte " << i << " xor " << flip << " was accepted";
    }
  }
  for (std::size_t n = 0; n < sealed.size(); ++n)
    ASSERT_TRUE(refused(sealed.substr(0, n), why)) << "truncated to " << n;
  // An unsealed recipe still loads (hand-written recipes need no seal).
  EXPECT_NO_THROW((void)ParseRecipe(kBase, "r.toml"));
}

// The recipes shipped in recipes/ are sealed, and their seals hold (after editing one, run
// `underfoot seal` on it).
TEST(Recipe, ShippedRecipesAreSealed) {
  for (const char* file : {"borealtc.toml", "hapmat.toml"}) {
    const std::string path = std::string(UNDERFOOT_FIXTURE_DIR "/../../recipes/") + file;
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << path;
    std::ostringstream s;
    s << in.rdbuf();
    EXPECT_EQ(s.str().rfind("# underfoot-checksum: crc32=", 0), 0U) << file << " is not sealed";
    EXPECT_EQ(SealRecipe(s.str()), s.str()) << file << ": its seal does not match its content";
    EXPECT_NO_THROW((void)LoadRecipe(path)) << file;
  }
}

// Issue 20: a class named "../evil" read and scored files outside --data. Every name a recipe
// declares passes the one name rule when read, refused naming file, line and key.
TEST(Recipe, NamesThatCouldLeaveTheDataFolderAreRefusedNamingTheLine) {
  auto e = ErrorOf(Replace(kBase, "classes = [\"A\", \"B\"]", "classes = [\"A\", \"../evil\"]"));
  EXPECT_NE(e.find("r.toml:5: dataset.classes[1]: class name '../evil' contains a path separator"), std::string::npos)
      << e;
  e = ErrorOf(Replace(kBase, "classes = [\"A\", \"B\"]", "classes = [\"..\", \"B\"]"));
  EXPECT_NE(e.find("r.toml:5: dataset.classes[0]: class name '..' contains '..'"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "classes = [\"A\", \"B\"]", "classes = [\"A\", \"B\\tC\"]"));
  EXPECT_NE(e.find("r.toml:5: dataset.classes[1]: class name 'B\\x09C' contains a control character (byte 0x09)"),
            std::string::npos)
      << e;
  e = ErrorOf(Replace(kBase, "classes = [\"A\", \"B\"]", "classes = [\"A\", \"" + std::string(200, 'x') + "\"]"));
  EXPECT_NE(e.find("is 200 bytes long (at most 128)"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "[streams.i]", "[streams.\"a\\\\b\"]"));
  EXPECT_NE(e.find("r.toml:11: streams.a\\b: stream name 'a\\b' contains a path separator"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "channels = [\"c\", \"v\"]", "channels = [\"c\", \"v/2\"]"));
  EXPECT_NE(e.find("r.toml:9: streams.w.channels[1]: channel name 'v/2' contains a path separator"), std::string::npos)
      << e;
  e = ErrorOf(Replace(kBase, "channels = [\"c\", \"v\"]", "channels = [\"c\", \"v-2\"]"));
  EXPECT_NE(e.find("r.toml:9: streams.w.channels[1]: \"v-2\" is not usable as a channel name"), std::string::npos) << e;
  e = ErrorOf(Replace(kBase, "p = \"c * v\"", "\"../p\" = \"c * v\""));
  EXPECT_NE(e.find("r.toml:19: derived.../p: derived channel name '../p' contains a path separator"), std::string::npos)
      << e;
  const std::string mixed =
      "partition_s = 2.0\n[evaluation.mixed]\nfolder = \"MIXED\"\nrun = \"00\"\nlabel_column = \"terrain\"";
  EXPECT_NO_THROW(ParseRecipe(Replace(kBase, "partition_s = 2.0", mixed), "r.toml"));
  e = ErrorOf(Replace(kBase, "partition_s = 2.0", Replace(mixed, "\"MIXED\"", "\"../MIXED\"")));
  EXPECT_NE(e.find("r.toml:39: evaluation.mixed.folder: folder name '../MIXED' contains a path separator"),
            std::string::npos)
      << e;
  e = ErrorOf(Replace(kBase, "partition_s = 2.0", Replace(mixed, "\"00\"", "\"../../00\"")));
  EXPECT_NE(e.find("r.toml:40: evaluation.mixed.run: run name '../../00' contains a path separator"), std::string::npos)
      << e;
}

// Issue 20: every number a recipe sizes has a bound, refused before any allocation with the key and
// the bound (docs/recipes.md, Bounds); hostile values are out of range, never a std::bad_alloc.
TEST(Recipe, HostileSizesAreRefusedNamingTheKeyAndTheBound) {
  const auto has = [](const std::string& e, const std::string& what) {
    EXPECT_NE(e.find(what), std::string::npos) << e;
  };
  has(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = 1e300")),
      "r.toml:22: windows.length_s: 1e+300 is out of range");
  has(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = nan")), "r.toml:22: windows.length_s: nan is out of range");
  has(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = -inf")),
      "r.toml:22: windows.length_s: -inf is out of range");
  has(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = -1")), "r.toml:22: windows.length_s: -1 is out of range");
  has(ErrorOf(Replace(kBase, "length_s = 1.0", "length_s = 200000")),
      "r.toml:22: windows.length_s: 200000 s is 2000000 clock samples at 10 Hz; at most 1048576 are allowed");
  has(ErrorOf(Replace(kBase, "rate_hz = 10", "rate_hz = 1e300")), "r.toml:17: clock.rate_hz: 1e+300 is out of range");
  has(ErrorOf(Replace(kBase, "rate_hz = 10", "rate_hz = inf")), "r.toml:17: clock.rate_hz: inf is out of range");
  has(ErrorOf(Replace(Replace(Replace(kBase, "rate_hz = 10", "rate_hz = 1e7"), "length_s = 1.0", "length_s = 0.1"),
                      "hop_s = 0.5", "hop_s = 200")),
      "r.toml:23: windows.hop_s: 200 s is 2000000000 clock samples at 10000000 Hz; at most 1073741824 are allowed");
  has(ErrorOf(Replace(Replace(Replace(kBase, "rate_hz = 10", "rate_hz = 1e3"), "nfft = 16", "nfft = 1024"),
                      "partition_s = 2.0", "partition_s = 2e6")),
      "r.toml:37: evaluation.partition_s: 2000000 s is 2000000000 clock samples at 1000 Hz; at most 1073741824 are "
      "allowed");
  has(ErrorOf(Replace(kBase, "nfft = 16", "nfft = 2097152")),
      "r.toml:30: features[1].nfft: 2097152 is out of range [2, 1048576]");
  // Channels: 257 in one stream.
  std::string many = "\"ax\"";
  for (int i = 0; i < 256; ++i) many += fmt::format(", \"x{}\"", i);
  has(ErrorOf(Replace(kBase, "channels = [\"ax\"]\nrequired", "channels = [" + many + "]\nrequired")),
      "r.toml:11: streams.i.channels: 257 channels, at most 256 are allowed");
  // Window x channels: 1e6 clock samples x 70 channels.
  many = "\"ax\"";
  for (int i = 0; i < 69; ++i) many += fmt::format(", \"x{}\"", i);
  has(ErrorOf(Replace(Replace(kBase, "channels = [\"ax\"]\nrequired", "channels = [" + many + "]\nrequired"),
                      "rate_hz = 10", "rate_hz = 1e6")),
      "r.toml:22: windows.length_s: 1000000 clock samples x 74 channels = 74000000 window values, at most 67108864");
  // Features: 10001 bands of one channel, after the 4 statistics of block 0.
  std::string bands = "[0, 2]";
  for (int i = 0; i < 10000; ++i) bands += ", [0, 2]";
  has(ErrorOf(Replace(kBase, "[[0, 2], [2, 5]]", "[" + bands + "]")),
      "features[1]: 10005 features in this and the blocks above, at most 10000 are allowed");
  std::string blocks;
  for (int i = 0; i < 257; ++i) blocks += "[[features]]\ncorrelations = [[\"c\", \"ax\"]]\n";
  has(ErrorOf(Replace(kBase, "[model]", blocks + "[model]")),
      "features: 260 [[features]] blocks, at most 256 are allowed");
  std::string layers = "8";
  for (int i = 0; i < 16; ++i) layers += ", 8";
  has(ErrorOf(Replace(kBase, "type = \"random_forest\"\nnum_trees = 7", "type = \"mlp\"\nhidden = [" + layers + "]")),
      "model.hidden: 17 hidden layers, at most 16 are allowed");
}

// Derived channels are evaluated in blocks (bounded memory): the same numbers as sample by sample,
// across block boundaries.
TEST(Expression, BlockwiseEvaluationEqualsSampleBySample) {
  const auto resolve = [](std::string_view n) -> std::optional<std::size_t> {
    if (n == "a") return 0;
    if (n == "b") return 1;
    return std::nullopt;
  };
  const auto e = Expression::Compile("-(a * b) + sqrt(abs(a)) / max(b, 0.5) - min(a, 2)", resolve);
  const std::size_t n = 4096 * 2 + 17;
  std::vector<double> a(n), b(n), out(n);
  for (std::size_t i = 0; i < n; ++i) {
    a[i] = std::sin(0.01 * static_cast<double>(i)) * 3;
    b[i] = std::cos(0.003 * static_cast<double>(i));
  }
  const std::vector<std::span<const double>> ch = {a, b};
  e.Evaluate(ch, out);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(out[i], e.EvaluateOne(std::vector<double>{a[i], b[i]})) << i;
}

TEST(Expression, EvaluatesWithPrecedenceAndFunctions) {
  const auto resolve = [](std::string_view n) -> std::optional<std::size_t> {
    if (n == "a") return 0;
    if (n == "b") return 1;
    return std::nullopt;
  };
  const auto e = Expression::Compile("-a + b * 2 - max(abs(a), 3) / sqrt(4)", resolve);
  const std::vector<double> v = {-5.0, 1.5};
  // 5 + 3 - 5 / 2 = 5.5
  EXPECT_DOUBLE_EQ(e.EvaluateOne(v), 5.5);
  EXPECT_EQ(e.inputs(), (std::vector<std::size_t>{0, 1}));
  const std::vector<double> a = {1, 2, 3}, b = {4, 5, 6};
  const std::vector<std::span<const double>> ch = {a, b};
  std::vector<double> out(3);
  Expression::Compile("(a - b) * min(a, 2)", resolve).Evaluate(ch, out);
  EXPECT_EQ(out, (std::vector<double>{-3, -6, -6}));
  EXPECT_THROW(Expression::Compile("a +", resolve), ExpressionError);
  EXPECT_THROW(Expression::Compile("max(a)", resolve), ExpressionError);
  EXPECT_THROW(Expression::Compile("abs(a, b)", resolve), ExpressionError);
  EXPECT_THROW(Expression::Compile("", resolve), ExpressionError);
}

// Found by fuzz_recipe: 40 000 nested parentheses overflowed the stack of the recursive parser.
// 64 levels compile; one more is refused with a message, and 40 000 are refused as well.
TEST(Expression, DeepNestingIsRefusedNotACrash) {
  const auto resolve = [](std::string_view n) -> std::optional<std::size_t> {
    if (n == "a") return 0;
    return std::nullopt;
  };
  const auto nested = [](std::size_t depth) { return std::string(depth, '(') + "a" + std::string(depth, ')'); };
  EXPECT_DOUBLE_EQ(Expression::Compile(nested(63), resolve).EvaluateOne(std::vector<double>{2.5}), 2.5);
  for (const std::size_t depth : {std::size_t{64}, std::size_t{40000}}) {
    try {
      (void)Expression::Compile(nested(depth), resolve);
      FAIL() << depth << " levels compiled";
    } catch (const ExpressionError& e) {
      EXPECT_NE(std::string(e.what()).find("nested more than 64 levels deep"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW((void)Expression::Compile(std::string(40000, '-') + "a", resolve), ExpressionError);
}

}  // namespace
}  // namespace underfoot::pipelines
