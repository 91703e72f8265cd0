// `underfoot seal RECIPE`: a first line with the recipe's CRC-32 and size (docs/recipes.md, Sealing).
#include <fmt/format.h>

#include <iostream>

#include "command.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe.hpp"

namespace underfoot::cli {
namespace {

class SealCommand final : public Command {
 public:
  explicit SealCommand(CLI::App& app)
      : Command(app.add_subcommand(
            "seal",
            "Seal a recipe file: a first line with its CRC-32 and size, so that a damaged, truncated or "
            "edited copy is refused (docs/recipes.md, Sealing)")) {
    app_->add_option("recipe", path_, "Recipe file, rewritten in place")->required();
  }

  void DeclarePaths(CommandPaths& /*paths*/) const override {}  // rewritten in place, on purpose

  int Run(const RunContext& ctx) override {
    const std::string sealed = pipelines::SealRecipe(io::ReadInputFile(path_, io::kRecipeLimits));
    // A recipe that does not load is not sealed.
    if (pipelines::IsMethodRecipe(sealed, path_)) {
      (void)pipelines::ParseMethodRecipe(sealed, path_, true);
    } else {
      (void)pipelines::ParseRecipe(sealed, path_);
    }
    // A fresh exclusive temporary file, fsynced and renamed (a planted RECIPE.tmp is never written through).
    io::WriteFileAtomically(path_, sealed);
    if (!ctx.quiet) std::cout << fmt::format("sealed {}: {}\n", path_, sealed.substr(0, sealed.find('\n')));
    return 0;
  }

 private:
  std::string path_;
};

}  // namespace

std::unique_ptr<Command> MakeSealCommand(CLI::App& app) { return std::make_unique<SealCommand>(app); }

}  // namespace underfoot::cli
