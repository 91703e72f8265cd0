// Method recipes (method.hpp): reading a method's tables through its one declaration of keys, the
// [quick] table over them, the key list for the docs, the shipped recipes and the registry.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "underfoot/io/input_file.hpp"
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/toml_reader.hpp"

namespace underfoot::pipelines {
namespace {

using detail::ParseToml;
using detail::TomlConfigReader;

std::string Shown(double v) { return fmt::format("{}", v); }
template <class T>
std::string ShownList(const std::vector<T>& v) {
  return fmt::format("[{}]", fmt::join(v, ", "));
}
std::string Quoted(const std::vector<std::string>& v) {
  std::vector<std::string> q;
  for (const auto& s : v) q.push_back("\"" + s + "\"");
  return fmt::format("[{}]", fmt::join(q, ", "));
}

}  // namespace

// ---- KeyLister

void KeyLister::Table(std::string_view name, std::string_view doc) {
  table_ = std::string(name);
  keys.push_back({table_, "", "table", "", "", std::string(doc)});
}
void KeyLister::Add(std::string_view key, std::string kind, std::string range, std::string value,
                    std::string_view doc) {
  keys.push_back({table_, std::string(key), std::move(kind), std::move(range), std::move(value), std::string(doc)});
}
void KeyLister::Count(std::string_view key, std::size_t& v, std::size_t lo, std::size_t hi, std::string_view doc) {
  Add(key, "integer", fmt::format("[{}, {}]", lo, hi), fmt::format("{}", v), doc);
}
void KeyLister::Integer(std::string_view key, int& v, int lo, int hi, std::string_view doc) {
  Add(key, "integer", fmt::format("[{}, {}]", lo, hi), fmt::format("{}", v), doc);
}
void KeyLister::Seed(std::string_view key, std::uint64_t& v, std::string_view doc) {
  Add(key, "integer", ">= 0", fmt::format("{}", v), doc);
}
void KeyLister::Real(std::string_view key, double& v, double lo, double hi, std::string_view doc) {
  Add(key, "number", fmt::format("[{}, {}]", lo, hi), Shown(v), doc);
}
void KeyLister::Positive(std::string_view key, double& v, double hi, std::string_view doc) {
  Add(key, "number", fmt::format("(0, {}]", hi), Shown(v), doc);
}
void KeyLister::Flag(std::string_view key, bool& v, std::string_view doc) {
  Add(key, "true/false", "", v ? "true" : "false", doc);
}
void KeyLister::Choice(std::string_view key, std::string& v, std::span<const std::string_view> choices,
                       std::string_view doc) {
  Add(key, "string", fmt::format("{}", fmt::join(choices, ", ")), "\"" + v + "\"", doc);
}
void KeyLister::Choices(std::string_view key, std::vector<std::string>& v, std::span<const std::string_view> choices,
                        bool allow_empty, std::string_view doc) {
  Add(key, allow_empty ? "list of strings (may be empty)" : "list of strings",
      fmt::format("{}", fmt::join(choices, ", ")), Quoted(v), doc);
}
void KeyLister::Reals(std::string_view key, std::vector<double>& v, double lo, double hi, std::string_view doc) {
  Add(key, "list of numbers", fmt::format("each in [{}, {}]", lo, hi), ShownList(v), doc);
}
void KeyLister::Integers(std::string_view key, std::vector<int>& v, int lo, int hi, std::string_view doc) {
  Add(key, "list of integers", fmt::format("each in [{}, {}]", lo, hi), ShownList(v), doc);
}
void KeyLister::Counts(std::string_view key, std::vector<std::size_t>& v, std::size_t lo, std::size_t hi,
                       std::string_view doc) {
  Add(key, "list of integers", fmt::format("each in [{}, {}]", lo, hi), ShownList(v), doc);
}

MethodReport Method::Evaluate(const MethodEnv& env) {
  const auto blocks = StudyBlocks();
  for (const auto& s : env.studies) {
    if (std::find(blocks.begin(), blocks.end(), s) == blocks.end())
      throw std::invalid_argument(fmt::format("--study: unknown '{}' ({})", s, fmt::join(blocks, ", ")));
  }
  return RunStudies(env);
}

std::string Method::Train(const MethodEnv& /*env*/, const std::filesystem::path& /*out*/) {
  throw std::invalid_argument(
      fmt::format("the {} method has no online model to train yet; `underfoot evaluate --recipe {}` runs its studies",
                  Name(), Name()));
}

// ---- The registry

namespace {

struct Registered {
  std::string_view name;
  std::unique_ptr<Method> (*make)();
};
constexpr std::array<Registered, 4> kMethods = {{
    {"foot_force", &MakeFootForceMethod},
    {"impact_pad", &MakeImpactPadMethod},
    {"skin_vibration", &MakeSkinVibrationMethod},
    {"wheel_energy", &MakeWheelEnergyMethod},
}};
constexpr std::array<std::string_view, kMethods.size()> kMethodNames = [] {
  std::array<std::string_view, kMethods.size()> n{};
  for (std::size_t i = 0; i < kMethods.size(); ++i) n[i] = kMethods[i].name;
  return n;
}();

}  // namespace

std::span<const std::string_view> MethodNames() { return kMethodNames; }

std::unique_ptr<Method> MakeMethod(std::string_view name) {
  for (const auto& m : kMethods)
    if (m.name == name) return m.make();
  return nullptr;
}

// ---- Reading

bool IsMethodRecipe(const std::string& text, const std::string& name) {
  // A seal line is a TOML comment: the whole text parses, and errors keep the file's line numbers.
  return ParseToml(text, name).contains("method");
}

MethodRecipe ParseMethodRecipe(const std::string& text, const std::string& name, bool quick,
                               const std::string& overrides, const std::string& overrides_name) {
  const bool sealed = CheckRecipeSeal(text, name);
  const toml::table root = ParseToml(text, name);
  const auto fail = [&](const toml::node* n, const std::string& key, const std::string& what) {
    throw RecipeError(
        fmt::format("{}:{}: {}: {}", name, n != nullptr ? static_cast<int>(n->source().begin.line) : 1, key, what));
  };
  if (const auto* key = root.get("sealed")) {
    if (!key->is_boolean()) fail(key, "sealed", "expected true or false");
    if (key->as_boolean()->get() && !sealed)
      fail(key, "sealed",
           "the recipe says it is sealed, but its first line is not a seal line (removed or damaged); seal it again "
           "with `underfoot seal` after checking its content");
  }
  const toml::node* version = root.get("recipe_version");
  if (version == nullptr) fail(nullptr, "recipe_version", "missing (an integer)");
  if (!version->is_integer()) fail(version, "recipe_version", "must be an integer");
  const auto v = *version->value<std::int64_t>();
  if (v < 1) fail(version, "recipe_version", fmt::format("{} is out of range [1, {}]", v, kRecipeVersion));
  if (v > kRecipeVersion)
    fail(version, "recipe_version",
         fmt::format("version {} is newer than this build understands ({})", v, kRecipeVersion));
  MethodRecipe out;
  out.source = name;
  const toml::node* n = root.get("name");
  if (n == nullptr || !n->is_string()) fail(n, "name", n == nullptr ? "missing (a string)" : "must be a string");
  out.name = *n->value<std::string>();
  if (out.name.empty() || !std::all_of(out.name.begin(), out.name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
      })) {
    fail(n, "name", "must be letters, digits, _ or - (it names the output files)");
  }
  const toml::node* m = root.get("method");
  if (!m->is_string()) fail(m, "method", "must be a string");
  const std::string method = *m->value<std::string>();
  out.method = MakeMethod(method);
  if (!out.method) fail(m, "method", fmt::format("\"{}\" is not one of: {}", method, fmt::join(MethodNames(), ", ")));

  TomlConfigReader reader(root, name, "");
  out.method->Describe(reader);
  constexpr std::array<std::string_view, 5> kTop = {"recipe_version", "sealed", "name", "method", "quick"};
  reader.CheckNothingUnknown(kTop);
  if (const toml::node* q = root.get("quick")) {
    if (!q->is_table()) fail(q, "quick", "must be a table");
    TomlConfigReader quick_reader(*q->as_table(), name, "quick");
    if (quick) {
      out.method->Describe(quick_reader);
    } else {
      // Read into a scratch instance so that a bad [quick] table is refused whether or not --quick is given.
      MakeMethod(method)->Describe(quick_reader);
    }
    quick_reader.CheckNothingUnknown({});
  }
  if (!overrides.empty()) {
    const toml::table over = ParseToml(overrides, overrides_name);
    TomlConfigReader over_reader(over, overrides_name, "");
    out.method->Describe(over_reader);
    over_reader.CheckNothingUnknown({});
  }
  return out;
}

std::optional<std::string_view> BuiltInRecipe(std::string_view name) {
  for (const auto& [n, text] : BuiltInRecipes())
    if (n == name) return text;
  return std::nullopt;
}

std::string ResolveRecipeText(const std::string& recipe, std::string& source) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(recipe, ec)) {
    source = recipe;
    return io::ReadInputFileAs<RecipeError>(recipe, io::kRecipeLimits);
  }
  if (const auto text = BuiltInRecipe(recipe)) {
    source = fmt::format("recipes/{}.toml (built in)", recipe);
    return std::string(*text);
  }
  std::vector<std::string_view> names;
  for (const auto& [n, text] : BuiltInRecipes()) names.push_back(n);
  throw RecipeError(fmt::format("--recipe {}: no such file, and not the name of a shipped recipe ({})", recipe,
                                fmt::join(names, ", ")));
}

}  // namespace underfoot::pipelines
