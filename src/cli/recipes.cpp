// `underfoot recipes [--show NAME] [--keys NAME]`: the recipes shipped in recipes/ (built into the
// binary), one recipe's text to start from, or the keys a method recipe or a model takes.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <iostream>
#include <stdexcept>

#include "command.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/method.hpp"

namespace underfoot::cli {
namespace {

class RecipesCommand final : public Command {
 public:
  explicit RecipesCommand(CLI::App& app)
      : Command(app.add_subcommand("recipes",
                                   "List the shipped recipes (recipes/, usable by name with --recipe), print one to "
                                   "start from (--show), or the keys a method recipe takes (--keys)")) {
    app_->add_option("--show", show_, "Print the shipped recipe NAME (to edit a copy: --show NAME > mine.toml)");
    app_->add_option("--keys", keys_,
                     "List every key of the method NAME, or of a [model] table of type NAME (random_forest, ...), "
                     "with its range and its default");
  }

  void DeclarePaths(CommandPaths& /*paths*/) const override {}

  int Run(const RunContext& /*ctx*/) override {
    if (!show_.empty()) {
      const auto text = pipelines::BuiltInRecipe(show_);
      if (!text)
        throw std::invalid_argument(fmt::format("--show {}: not a shipped recipe ({})", show_, ShippedRecipeNames()));
      std::cout << *text;
      return 0;
    }
    if (!keys_.empty()) {
      if (auto method = pipelines::MakeMethod(keys_)) {
        std::cout << fmt::format("method {} (docs/{}); study blocks: {}\n", method->Name(), method->Doc(),
                                 fmt::join(method->StudyBlocks(), ", "));
        PrintKeys(pipelines::KeyLister::Of(*method));
        std::cout << "\n[quick]  the same tables, with what --quick changes (e.g. quick.study.repetitions)\n";
        return 0;
      }
      if (auto spec = models::train::DefaultModelSpec(keys_)) {
        ModelTable model{std::move(*spec), keys_};
        PrintKeys(pipelines::KeyLister::Of(model));
        return 0;
      }
      throw std::invalid_argument(fmt::format("--keys {}: not a method ({}) nor a model ({})", keys_,
                                              fmt::join(pipelines::MethodNames(), ", "),
                                              fmt::join(models::train::kClassifierKinds, ", ")));
    }
    for (const auto& [name, text] : pipelines::BuiltInRecipes()) {
      const std::string t(text);
      const bool method = pipelines::IsMethodRecipe(t, std::string(name));
      std::cout << fmt::format("{:<16} {}  recipes/{}.toml\n", name, method ? "method recipe " : "dataset recipe",
                               name);
    }
    return 0;
  }

 private:
  /// A dataset recipe's [model] table for one model kind, as a block that declares its keys.
  struct ModelTable {
    models::train::ModelSpec spec;
    std::string type;
    void Describe(pipelines::ConfigVisitor& v) {
      v.Table("model", fmt::format("type = \"{}\" (docs/recipes.md, [model])", type));
      models::train::DescribeModel(spec, v);
    }
  };
  static void PrintKeys(const std::vector<pipelines::ConfigKey>& keys) {
    for (const auto& k : keys) {
      if (k.key.empty()) {
        std::cout << fmt::format("\n[{}]  {}\n", k.table, k.doc);
      } else {
        std::cout << fmt::format("  {} = {}   ({}{}{})  {}\n", k.key, k.value, k.kind, k.range.empty() ? "" : " ",
                                 k.range, k.doc);
      }
    }
  }
  std::string show_, keys_;
};

}  // namespace

std::unique_ptr<Command> MakeRecipesCommand(CLI::App& app) { return std::make_unique<RecipesCommand>(app); }

}  // namespace underfoot::cli
