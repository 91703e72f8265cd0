#pragma once
/// Self-contained HTML report of a foot-force evaluation: inline CSS and SVG only (no script, no
/// external resource), so it opens anywhere, offline, with no network request. Confusion matrices
/// are drawn as heatmaps (<svg class="heatmap">), descriptor curves per surface as line plots
/// (<svg class="curves">).
#include <filesystem>
#include <string>

#include "underfoot/eval/foot_force_eval.hpp"

namespace underfoot::eval {

struct ReportContext {
  std::string title = "Underfoot foot-force evaluation";
  /// Where the data came from (file name or "simulated, seed 1").
  std::string source;
  /// Extra key/value lines shown under the title (window length, points, ...).
  std::vector<std::pair<std::string, std::string>> settings;
};

std::string RenderFootForceReport(const FootForceEvaluation& e, const ReportContext& context);
void WriteFootForceReport(const std::filesystem::path& path, const FootForceEvaluation& e,
                          const ReportContext& context);

}  // namespace underfoot::eval
