#include "underfoot/eval/html_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "underfoot/eval/svg.hpp"

namespace underfoot::eval {
namespace {

using features::Descriptor;
using features::DescriptorName;

std::string Escape(const std::string& s) { return HtmlEscape(s); }

std::string Heatmap(const MultiClassResult& m, const std::vector<std::string>& classes, const std::string& title) {
  return ConfusionHeatmap(m.confusion, classes, title,
                          fmt::format("accuracy {:.1f} %, AP {:.1f} %", 100 * m.confusion.MeanDiagonalAccuracy(),
                                      100 * m.confusion.AveragePrecision()),
                          "strides");
}

std::string CurvePlot(const FootForceEvaluation& e, std::size_t d) {
  const auto& means = e.class_mean_curves[d];
  const auto& sds = e.class_std_curves[d];
  const int width = 560, height = 260, left = 60, right = 14, top = 28, bottom = 34;
  double ymax = 0.0;
  for (std::size_t c = 0; c < means.size(); ++c) {
    for (std::size_t j = 0; j < means[c].size(); ++j) ymax = std::max(ymax, means[c][j] + sds[c][j]);
  }
  if (!(ymax > 0.0)) ymax = 1.0;
  const std::size_t dim = e.dim;
  const auto px = [&](std::size_t j) {
    return left + (width - left - right) * static_cast<double>(j) / static_cast<double>(dim > 1 ? dim - 1 : 1);
  };
  const auto py = [&](double v) { return top + (height - top - bottom) * (1.0 - v / ymax); };
  std::string s;
  auto it = std::back_inserter(s);
  const std::string name(DescriptorName(static_cast<Descriptor>(d)));
  fmt::format_to(it,
                 "<figure><svg class=\"curves\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" role=\"img\" "
                 "aria-label=\"{} curves\">\n",
                 width, height, width, height, name);
  fmt::format_to(it, "<text x=\"{}\" y=\"18\" class=\"t\">{}: mean ± 1 sd over training strides</text>\n", left, name);
  fmt::format_to(it, "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#999\"/>\n", left, height - bottom,
                 width - right, height - bottom);
  fmt::format_to(it, "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#999\"/>\n", left, top, left,
                 height - bottom);
  for (int t = 0; t <= 4; ++t) {
    const double v = ymax * t / 4.0;
    fmt::format_to(it, "<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\" class=\"l\">{:.3g}</text>\n", left - 4,
                   py(v) + 4, v);
  }
  if (e.dim == 2 * e.points) {
    const double x = (px(e.points - 1) + px(e.points)) / 2;
    fmt::format_to(it,
                   "<line x1=\"{:.1f}\" y1=\"{}\" x2=\"{:.1f}\" y2=\"{}\" stroke=\"#bbb\" stroke-dasharray=\"4 3\"/>\n",
                   x, top, x, height - bottom);
    fmt::format_to(it, "<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">left foot</text>\n",
                   (px(0) + x) / 2, height - 12);
    fmt::format_to(it, "<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">right foot</text>\n",
                   (x + px(dim - 1)) / 2, height - 12);
  }
  for (std::size_t c = 0; c < means.size(); ++c) {
    const char* colour = CategoryColour(c);
    std::string band, line;
    for (std::size_t j = 0; j < dim; ++j) band += fmt::format("{:.1f},{:.1f} ", px(j), py(means[c][j] + sds[c][j]));
    for (std::size_t j = dim; j-- > 0;)
      band += fmt::format("{:.1f},{:.1f} ", px(j), py(std::max(0.0, means[c][j] - sds[c][j])));
    for (std::size_t j = 0; j < dim; ++j) line += fmt::format("{:.1f},{:.1f} ", px(j), py(means[c][j]));
    fmt::format_to(it, "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"0.12\" stroke=\"none\"/>\n", band, colour);
    fmt::format_to(it, "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>\n", line, colour);
  }
  fmt::format_to(it, "</svg></figure>\n");
  return s;
}

}  // namespace

std::string RenderFootForceReport(const FootForceEvaluation& e, const ReportContext& ctx) {
  std::string s;
  auto it = std::back_inserter(s);
  s += ReportHead(ctx.title);
  fmt::format_to(it, "<p>Source: {}</p>\n<p>", Escape(ctx.source));
  for (const auto& [k, v] : ctx.settings) fmt::format_to(it, "{}: <b>{}</b> &nbsp; ", Escape(k), Escape(v));
  fmt::format_to(it, "</p>\n");
  const auto& fused = e.Find("fused");
  double best = 0.0;
  std::string best_name;
  for (const auto d : e.protocol.descriptors) {
    const double a = e.Find(std::string(DescriptorName(d))).confusion.MeanDiagonalAccuracy();
    if (a > best) {
      best = a;
      best_name = DescriptorName(d);
    }
  }
  fmt::format_to(
      it,
      "<p class=\"kpi\">Fused multi-class accuracy <b>{:.1f} %</b>, average precision <b>{:.1f} %</b>; best "
      "single descriptor ({}) {:.1f} %; online recognizer (k = 1, one reference per surface, fused) {:.1f} %. "
      "Published on the real robot: fused 90.4 %, AP 91.49 %, single descriptors 64–74 %.</p>\n",
      100 * fused.confusion.MeanDiagonalAccuracy(), 100 * fused.confusion.AveragePrecision(), best_name, 100 * best,
      100 * e.Find("online_fused").confusion.MeanDiagonalAccuracy());

  fmt::format_to(
      it, "<h2>(b) Multi-class one-vs-all confusion matrices, per descriptor (k = {})</h2>\n<div class=\"grid\">\n",
      e.protocol.multi_k);
  for (const auto d : e.protocol.descriptors) {
    const std::string name(DescriptorName(d));
    s += Heatmap(e.Find(name), e.classes, name);
  }
  fmt::format_to(it, "</div>\n<h2>(c) Fused descriptor and (d) online recognizer</h2>\n<div class=\"grid\">\n");
  s += Heatmap(fused, e.classes, "fused, four kNN (k = 3)");
  s += Heatmap(e.Find("online_fused"), e.classes, "online, k = 1 vs references");
  fmt::format_to(
      it, "</div>\n<table><tr><th class=\"n\">surface</th><th>fused precision %</th><th>fused recall %</th></tr>\n");
  for (std::size_t c = 0; c < e.classes.size(); ++c) {
    fmt::format_to(it, "<tr><td class=\"n\">{}</td><td>{:.1f}</td><td>{:.1f}</td></tr>\n", Escape(e.classes[c]),
                   100 * fused.confusion.Precision(c), 100 * fused.confusion.RowNormalised(c, c));
  }
  fmt::format_to(it, "</table>\n<h2>Multi-class accuracy by k</h2>\n<table><tr><th class=\"n\">descriptor</th>");
  for (const auto k : e.protocol.ks) fmt::format_to(it, "<th>k = {}</th>", k);
  fmt::format_to(it, "</tr>\n");
  for (std::size_t di = 0; di < e.protocol.descriptors.size(); ++di) {
    fmt::format_to(it, "<tr><td class=\"n\">{}</td>", DescriptorName(e.protocol.descriptors[di]));
    for (const double a : e.multi_accuracy_by_k[di]) fmt::format_to(it, "<td>{:.1f}</td>", 100 * a);
    fmt::format_to(it, "</tr>\n");
  }
  fmt::format_to(it, "</table>\n<h2>Descriptor curves per surface</h2>\n<p class=\"legend\">");
  for (std::size_t c = 0; c < e.classes.size(); ++c) {
    fmt::format_to(it, "<span><i style=\"background:{}\"></i>{}</span>", CategoryColour(c), Escape(e.classes[c]));
  }
  fmt::format_to(it, "</p>\n<div class=\"grid\">\n");
  for (std::size_t d = 0; d < features::kNumDescriptors; ++d) s += CurvePlot(e, d);
  fmt::format_to(it,
                 "</div>\n<h2>(a) Binary one-vs-one: {} positive (accuracy % / precision %)</h2>\n<table><tr><th "
                 "class=\"n\">negative</th><th class=\"n\">descriptor</th>",
                 Escape(e.protocol.positive));
  for (const auto k : e.protocol.ks) fmt::format_to(it, "<th>k = {}</th>", k);
  fmt::format_to(it, "</tr>\n");
  for (std::size_t i = 0; i < e.binary.size(); i += e.protocol.ks.size()) {
    fmt::format_to(it, "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td>", Escape(e.binary[i].negative),
                   DescriptorName(e.binary[i].descriptor));
    for (std::size_t j = 0; j < e.protocol.ks.size(); ++j) {
      const auto& b = e.binary[i + j].counts;
      fmt::format_to(it, "<td>{:.1f} / {:.1f}</td>", 100 * b.Accuracy(), 100 * b.Precision());
    }
    fmt::format_to(it, "</tr>\n");
  }
  fmt::format_to(it, "</table>\n");
  for (const auto& n : e.notes) fmt::format_to(it, "<p>Note: {}</p>\n", Escape(n));
  fmt::format_to(it, "</body></html>\n");
  return s;
}

void WriteFootForceReport(const std::filesystem::path& path, const FootForceEvaluation& e,
                          const ReportContext& context) {
  WriteTextFile(path, RenderFootForceReport(e, context));
}

}  // namespace underfoot::eval
