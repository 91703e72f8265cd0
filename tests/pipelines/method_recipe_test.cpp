// Method recipes (pipelines/method.hpp): the shipped recipes state every default, the reader checks
// every key against the method's one declaration (names the file, the line and the key), [quick]
// overrides the same keys, and a recipe names its shipped file from any folder.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe.hpp"

namespace underfoot::pipelines {
namespace {

std::vector<ConfigKey> Keys(Method& m) { return KeyLister::Of(m); }

std::string ValueOf(Method& m, const std::string& table, const std::string& key) {
  for (const auto& k : Keys(m))
    if (k.table == table && k.key == key) return k.value;
  ADD_FAILURE() << "no key " << table << "." << key;
  return {};
}

std::string ErrorOf(const std::string& text, bool quick = false) {
  try {
    (void)ParseMethodRecipe(text, "r.toml", quick);
  } catch (const RecipeError& e) {
    return e.what();
  }
  return "(no error)";
}

const std::string kHead = "recipe_version = 1\nname = \"pad\"\nmethod = \"impact_pad\"\n";

TEST(MethodRecipe, EveryShippedMethodRecipeStatesTheCodeDefaults) {
  // The shipped recipes say "every key is optional (the value below is the default)": each one,
  // read, holds exactly the values of a method left at its code defaults, key for key.
  std::size_t method_recipes = 0;
  for (const auto& [name, text] : BuiltInRecipes()) {
    if (!IsMethodRecipe(std::string(text), std::string(name))) continue;
    ++method_recipes;
    auto read = ParseMethodRecipe(std::string(text), std::string(name), false);
    auto fresh = MakeMethod(read.method->Name());
    ASSERT_NE(fresh, nullptr);
    const auto a = Keys(*read.method), b = Keys(*fresh);
    ASSERT_EQ(a.size(), b.size()) << name;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].table + "." + a[i].key + " = " + a[i].value, b[i].table + "." + b[i].key + " = " + b[i].value)
          << name;
    }
    // And every declared key is written out in the shipped file (a newcomer sees all of them).
    for (const auto& k : b) {
      if (k.key.empty()) {
        EXPECT_NE(std::string(text).find("[" + k.table + "]"), std::string::npos) << name << ": table " << k.table;
      } else {
        EXPECT_NE(std::string(text).find("\n" + k.key + " = "), std::string::npos)
            << name << ": " << k.table << "." << k.key;
      }
    }
    EXPECT_EQ(read.name, name);
  }
  EXPECT_EQ(method_recipes, MethodNames().size());
}

TEST(MethodRecipe, QuickTableOverridesOnlyWithQuick) {
  const std::string text = kHead + "[study]\nrepetitions = 7\n[quick]\nstudy.repetitions = 3\nsimulator.sets = 2\n";
  auto slow = ParseMethodRecipe(text, "r.toml", false);
  auto quick = ParseMethodRecipe(text, "r.toml", true);
  EXPECT_EQ(ValueOf(*slow.method, "study", "repetitions"), "7");
  EXPECT_EQ(ValueOf(*quick.method, "study", "repetitions"), "3");
  EXPECT_EQ(ValueOf(*slow.method, "simulator", "sets"), "4");
  EXPECT_EQ(ValueOf(*quick.method, "simulator", "sets"), "2");
  // The shipped impact_pad recipe's quick mode is the CI protocol of docs/impact_pad.md.
  auto shipped = ParseMethodRecipe(std::string(*BuiltInRecipe("impact_pad")), "impact_pad", true);
  EXPECT_EQ(ValueOf(*shipped.method, "study", "trees"), "20");
  EXPECT_EQ(ValueOf(*shipped.method, "simulator", "impacts_per_run"), "10");
}

TEST(MethodRecipe, ErrorsNameTheFileTheLineAndTheKey) {
  EXPECT_EQ(ErrorOf(kHead + "[study]\ntrees = 0\n"), "r.toml:5: study.trees: 0 is out of range [1, 10000]");
  EXPECT_EQ(ErrorOf(kHead + "[study]\ntrees = 2.5\n"), "r.toml:5: study.trees: must be an integer");
  EXPECT_EQ(ErrorOf(kHead + "[study]\ntres = 5\n").substr(0, 41), "r.toml:5: study.tres: unknown key (known ");
  EXPECT_EQ(ErrorOf(kHead + "[stduy]\ntrees = 5\n").substr(0, 36), "r.toml:4: stduy: unknown key (known ");
  EXPECT_EQ(ErrorOf(kHead + "[study]\nblocks = [\"compare\", \"bogus\"]\n"),
            "r.toml:5: study.blocks[1]: \"bogus\" is not one of: compare, changes, sensors, corruption, pca, trials, "
            "open_set");
  EXPECT_EQ(ErrorOf(kHead + "[study]\nblocks = [\"pca\", \"pca\"]\n"),
            "r.toml:5: study.blocks[1]: \"pca\" is listed twice");
  EXPECT_EQ(ErrorOf(kHead + "[study]\nblocks = []\n"), "r.toml:5: study.blocks: must not be empty");
  EXPECT_EQ(ErrorOf(kHead + "[study]\ncorruption_ratios = [0.5, nan]\n"),
            "r.toml:5: study.corruption_ratios[1]: nan is out of range [0, 1]");
  EXPECT_EQ(ErrorOf(kHead + "[memory]\nform = \"cubic\"\n"),
            "r.toml:5: memory.form: \"cubic\" is not one of: linear, polynomial, exponential");
  EXPECT_EQ(ErrorOf(kHead + "study = 3\n"), "r.toml:4: study: must be a table");
  // A bad [quick] table is refused with or without --quick.
  EXPECT_EQ(ErrorOf(kHead + "[quick]\nstudy.trees = -1\n", false),
            "r.toml:5: quick.study.trees: -1 is out of range [1, 10000]");
  EXPECT_EQ(ErrorOf(kHead + "[quick]\nstudy.tres = 1\n", true).substr(0, 47),
            "r.toml:5: quick.study.tres: unknown key (known ");
  EXPECT_EQ(ErrorOf("recipe_version = 1\nname = \"x\"\nmethod = \"impact_padd\"\n"),
            "r.toml:3: method: \"impact_padd\" is not one of: foot_force, impact_pad, skin_vibration, wheel_energy");
  EXPECT_EQ(ErrorOf("recipe_version = 9\nname = \"x\"\nmethod = \"impact_pad\"\n"),
            "r.toml:1: recipe_version: version 9 is newer than this build understands (1)");
  EXPECT_EQ(ErrorOf("recipe_version = 1\nname = \"a b\"\nmethod = \"impact_pad\"\n"),
            "r.toml:2: name: must be letters, digits, _ or - (it names the output files)");
  EXPECT_EQ(ErrorOf("recipe_version = 1\nname = \"x\"\nmethod = \"impact_pad\"\n[study\n").substr(0, 23),
            "r.toml:4: TOML syntax: ");
}

TEST(MethodRecipe, ADatasetRecipeReaderRefusesAMethodRecipeByName) {
  try {
    (void)ParseRecipe(std::string(*BuiltInRecipe("wheel_energy")), "wheel_energy.toml");
    FAIL() << "a method recipe was read as a dataset recipe";
  } catch (const RecipeError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_energy.toml:11: method: a method recipe"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(IsMethodRecipe(std::string(*BuiltInRecipe("impact_pad")), "impact_pad"));
  EXPECT_FALSE(IsMethodRecipe(std::string(*BuiltInRecipe("borealtc")), "borealtc"));
}

TEST(MethodRecipe, SealedMethodRecipesAreVerified) {
  const std::string sealed = SealRecipe(kHead + "[study]\ntrees = 30\n");
  EXPECT_EQ(ValueOf(*ParseMethodRecipe(sealed, "s.toml", false).method, "study", "trees"), "30");
  std::string edited = sealed;
  edited.replace(edited.find("30"), 2, "31");
  EXPECT_NE(ErrorOf(edited).find("checksum mismatch"), std::string::npos) << ErrorOf(edited);
  // A TOML error in a sealed recipe names the file's own line (the seal line counts).
  std::string broken = sealed;  // seal, sealed = true, the 3 head lines, then [study] on line 6
  broken.replace(broken.find("[study]"), 7, "[study");
  try {
    (void)IsMethodRecipe(broken, "s.toml");
    FAIL() << "a TOML syntax error was accepted";
  } catch (const RecipeError& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, 23), "s.toml:6: TOML syntax: ") << e.what();
  }
}

TEST(MethodRecipe, NamesResolveToTheShippedRecipes) {
  std::string source;
  EXPECT_EQ(ResolveRecipeText("impact_pad", source), std::string(*BuiltInRecipe("impact_pad")));
  EXPECT_EQ(source, "recipes/impact_pad.toml (built in)");
  try {
    (void)ResolveRecipeText("impact-pad", source);
    FAIL();
  } catch (const RecipeError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--recipe impact-pad: no such file, and not the name of a shipped recipe (borealtc, foot_force, "
              "foot_force_strides, hapmat, impact_pad, skin_vibration, wheel_energy)");
  }
}

}  // namespace
}  // namespace underfoot::pipelines
