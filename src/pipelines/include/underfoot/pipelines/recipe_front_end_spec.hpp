#pragma once
/// A recipe model's front end as the plain data of features::RecipeFrontEndSpec (the heap-free
/// front end the firmware runs, docs/mcu.md "Recipe models"), with the arrays it points into.
#include <cstdint>
#include <vector>

#include "underfoot/features/recipe_front_end.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {

struct OwnedRecipeFrontEndSpec {
  std::vector<features::RecipeStreamInfo> streams;
  std::vector<std::uint32_t> channel_streams;
  std::vector<features::RecipeDerivedInfo> derived;
  std::vector<features::RecipeInstr> program;
  std::vector<features::RecipeBlockInfo> blocks;
  std::vector<std::uint16_t> block_channels;
  std::vector<features::WindowStat> stats;
  std::vector<features::FrequencyBand> bands;
  std::vector<std::uint16_t> pairs;
  std::vector<features::Descriptor> curves;
  std::vector<std::uint32_t> feature_streams;
  features::RecipeFrontEndSpec spec;  ///< points into the vectors above (do not copy this struct)
  OwnedRecipeFrontEndSpec() = default;
  OwnedRecipeFrontEndSpec(const OwnedRecipeFrontEndSpec&) = delete;
  OwnedRecipeFrontEndSpec& operator=(const OwnedRecipeFrontEndSpec&) = delete;
  /// The largest sizes, for the front end's template capacities.
  std::size_t max_width = 0, max_stats = 1, max_nfft = 2;
};

/// The spec of `model`'s front end, with the live recognizer's silence and jump rules (`options`,
/// as RecipeLiveRecognizer resolves them). Throws std::invalid_argument for what has no
/// fixed-size form (more than 65535 channels or features).
void MakeRecipeFrontEndSpec(const RecipeModel& model, const RecipeLiveConfig& options, OwnedRecipeFrontEndSpec& out);

}  // namespace underfoot::pipelines
