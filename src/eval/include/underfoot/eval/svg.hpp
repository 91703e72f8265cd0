#pragma once
/// Building blocks of the static HTML reports (inline CSS and SVG, no script, CSP default-src
/// 'none'): escaping, the page head, the confusion-matrix heatmap, horizontal bar charts.
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "underfoot/eval/metrics.hpp"

namespace underfoot::eval {

std::string HtmlEscape(const std::string& s);
/// Sequential white-to-navy colour for a share in [0, 1].
std::string HeatColour(double v);
/// Distinct categorical colour i (cycles after 8).
const char* CategoryColour(std::size_t i);

/// `<!DOCTYPE html>` to `<body><h1>title</h1>` with the shared style sheet.
std::string ReportHead(const std::string& title);

/// A row-normalised confusion heatmap (<svg class="heatmap">); `headline` follows the title;
/// `unit` names the counted things in the cell tooltips ("strides", "windows").
std::string ConfusionHeatmap(const ConfusionMatrix& m, const std::vector<std::string>& classes,
                             const std::string& title, const std::string& headline, const std::string& unit);

/// Horizontal bars (<svg class="bars">): one row per label, one bar per series, values in [0, max];
/// a non-finite value draws no bar (no value for that label).
struct BarSeries {
  std::string name;
  std::vector<double> values;
};
std::string BarChart(const std::string& title, const std::vector<std::string>& labels,
                     const std::vector<BarSeries>& series, double max_value, const std::string& value_format);

/// A line chart (<svg class="lines">): one polyline with point markers per series over shared
/// x values; an optional band of +- `sd` around each line; `marker_x` (if finite) draws a dashed
/// vertical line labelled `marker_label` (e.g. a crossover). The title should fit in about 75
/// characters.
struct LineSeries {
  std::string name;
  std::vector<double> x, y, sd;  // sd empty or one per point
  /// Colour index (CategoryColour); -1: the series' position.
  int colour = -1;
  /// A dashed line without point markers (e.g. a fitted model over measured points).
  bool dashed = false;
};
std::string LineChart(const std::string& title, const std::string& x_label, const std::string& y_label,
                      const std::vector<LineSeries>& series, double y_min, double y_max, double marker_x = std::nan(""),
                      const std::string& marker_label = "");

/// Writes `content` to `path` atomically (io/output_file.hpp); throws io::OutputFileError naming the file.
void WriteTextFile(const std::filesystem::path& path, const std::string& content);

}  // namespace underfoot::eval
