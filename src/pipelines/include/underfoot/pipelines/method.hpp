#pragma once
/// The built-in methods as recipes (docs/recipes.md, "Method recipes"). A method recipe is a TOML
/// file with a `method` key naming one of the registered methods (impact_pad, wheel_energy,
/// skin_vibration, foot_force); its tables are the parameters of that method's blocks, declared once
/// by the method (block_config.hpp) and read with the same checks as any recipe; its [quick] table
/// holds what `--quick` (the CI mode) changes, in the same tables. The four shipped ones are in
/// recipes/ and built into the binary, so `--recipe impact_pad` finds recipes/impact_pad.toml from
/// any folder.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/pipelines/block_config.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::pipelines {

using MethodProgress = std::function<void(const std::string& step, std::size_t done, std::size_t total)>;

/// What a run of a method needs from the caller (the command line).
struct MethodEnv {
  bool quick = false;  ///< apply the recipe's [quick] table
  std::size_t threads = 2;
  MethodProgress progress;
  /// A recorded dataset (the method's recorded-data study; foot_force: a recording CSV), or empty.
  std::filesystem::path data;
  /// The study blocks to run: a subset of the recipe's study.blocks, or empty for all of them.
  std::vector<std::string> studies;
  std::size_t repetitions = 0;         ///< impact_pad: repetitions of the grouped split (0 = the recipe's)
  std::filesystem::path features_in;   ///< impact_pad: rerun on an exported feature matrix
  std::filesystem::path features_out;  ///< impact_pad: export the feature matrix
};

/// What an evaluation produces: the tables printed, the JSON document and the HTML report.
struct MethodReport {
  std::string name;    ///< out/<name>.json and out/<name>.html by default
  std::string tables;  ///< printed on stdout
  std::string json;    ///< the JSON document (one trailing newline)
  std::function<void(const std::filesystem::path&)> write_html;
  std::string json_label = "JSON", html_label = "Report";  ///< as the command prints the paths
};

/// A method: its parameters and its study blocks. Each instance holds one set of parameters (its
/// Config, the code defaults until a recipe is read into it).
class Method {
 public:
  Method() = default;
  Method(const Method&) = delete;
  Method& operator=(const Method&) = delete;
  virtual ~Method() = default;

  [[nodiscard]] virtual std::string_view Name() const = 0;
  /// docs/<Doc()>: the method's page.
  [[nodiscard]] virtual std::string_view Doc() const = 0;
  /// The study blocks a recipe may select in study.blocks, in the order they run.
  [[nodiscard]] virtual std::span<const std::string_view> StudyBlocks() const = 0;
  /// Declares every parameter (tables and keys) to `v`.
  virtual void Describe(ConfigVisitor& v) = 0;
  /// Runs the selected study blocks (or, with env.data, the recorded-data study). A name in
  /// env.studies that is not one of StudyBlocks() is refused here, for every method.
  MethodReport Evaluate(const MethodEnv& env);
  /// Trains the method's online model (its [train] table, on its source) and writes the model
  /// file `out` (the parent folder must exist); returns the summary line. The default throws
  /// std::invalid_argument: the method has no online model.
  virtual std::string Train(const MethodEnv& env, const std::filesystem::path& out);

 protected:
  /// Evaluate's work, once env.studies is known to name only study blocks.
  virtual MethodReport RunStudies(const MethodEnv& env) = 0;
};

/// The registered methods (method_<name>.cpp each).
std::unique_ptr<Method> MakeFootForceMethod();
std::unique_ptr<Method> MakeImpactPadMethod();
std::unique_ptr<Method> MakeSkinVibrationMethod();
std::unique_ptr<Method> MakeWheelEnergyMethod();

/// The foot-force evaluation of a recording (docs/foot_force.md) as a report (the foot_force
/// method's and `demo`'s).
MethodReport EvaluateFootForceRecording(const io::FootForceRecording& rec, const FootForceFeatureConfig& params,
                                        const std::string& source, std::uint64_t seed, const MethodProgress& progress);
/// The foot-force feature parameters' keys ([features]).
void Describe(FootForceFeatureConfig& params, ConfigVisitor& v);

/// The registered methods' names, in a fixed order.
std::span<const std::string_view> MethodNames();
/// A fresh instance of the method `name` with its code defaults, or nullptr.
std::unique_ptr<Method> MakeMethod(std::string_view name);

/// A method recipe read: the method with the recipe's parameters.
struct MethodRecipe {
  std::string source;  ///< the file, or "recipes/<name>.toml (built in)"
  std::string name;
  std::unique_ptr<Method> method;
};

/// True when `text` is a method recipe (has a top-level `method` key); false for a dataset recipe.
/// Throws RecipeError on text that is not TOML.
bool IsMethodRecipe(const std::string& text, const std::string& name);

/// Reads a method recipe: `recipe_version`, `name`, `method`, then the method's tables, every key
/// checked against its declaration; with `quick`, the [quick] table's values over them; then
/// `overrides`, TOML text of the same tables ("study.trees = 50": `--set` and the command line's
/// own flags), named `overrides_name` in messages.
MethodRecipe ParseMethodRecipe(const std::string& text, const std::string& name, bool quick,
                               const std::string& overrides = {}, const std::string& overrides_name = "--set");

/// The recipes shipped in recipes/ and built into the binary: (name, text), sorted by name.
std::span<const std::pair<std::string_view, std::string_view>> BuiltInRecipes();
/// The text of the shipped recipe `name` (without ".toml"), or nullopt.
std::optional<std::string_view> BuiltInRecipe(std::string_view name);

/// The recipe `--recipe` names: an existing file, or else a shipped recipe's name. Returns the text
/// and sets `source` to the file or "recipes/<name>.toml (built in)". Throws RecipeError when it
/// is neither, listing the shipped names.
std::string ResolveRecipeText(const std::string& recipe, std::string& source);

}  // namespace underfoot::pipelines
