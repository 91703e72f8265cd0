#include "underfoot/eval/svg.hpp"

#include <fmt/args.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "underfoot/io/output_file.hpp"

namespace underfoot::eval {

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string HeatColour(double v) {
  v = std::clamp(v, 0.0, 1.0);
  const std::array<double, 3> lo = {247, 251, 255}, hi = {8, 48, 107};
  const auto ch = [&](std::size_t i) { return static_cast<int>(std::lround(lo[i] + (hi[i] - lo[i]) * v)); };
  return fmt::format("rgb({},{},{})", ch(0), ch(1), ch(2));
}

const char* CategoryColour(std::size_t i) {
  static constexpr std::array<const char*, 8> kColours = {"#1b9e77", "#d95f02", "#7570b3", "#e7298a",
                                                          "#e6ab02", "#1f78b4", "#a6761d", "#666666"};
  return kColours[i % kColours.size()];
}

std::string ReportHead(const std::string& title) {
  return fmt::format(R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; img-src data:">
<title>{0}</title>
<style>
body{{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:24px;color:#222;max-width:1240px}}
h1{{font-size:22px}} h2{{font-size:18px;margin-top:28px;border-bottom:1px solid #ddd}}
.grid{{display:flex;flex-wrap:wrap;gap:12px}} figure{{margin:0}} figcaption{{font-size:12px;color:#666}}
table{{border-collapse:collapse;font-size:13px}} td,th{{border:1px solid #ddd;padding:3px 7px;text-align:right}}
th{{background:#f4f4f4}} td.n,th.n{{text-align:left}} .t{{font-size:14px;font-weight:600}} .l{{font-size:11px;fill:#333}}
.v{{font-size:12px}} .legend span{{display:inline-block;margin-right:14px;font-size:13px}}
.legend i{{display:inline-block;width:14px;height:4px;margin-right:5px;vertical-align:middle}}
.kpi{{font-size:15px}} .kpi b{{font-size:20px}}
</style></head><body>
<h1>{0}</h1>
)",
                     HtmlEscape(title));
}

std::string ConfusionHeatmap(const ConfusionMatrix& m, const std::vector<std::string>& classes,
                             const std::string& title, const std::string& headline, const std::string& unit) {
  const std::size_t n = classes.size();
  if (m.num_classes() != n) {  // a matrix of another size (an empty one: nothing was counted)
    throw std::invalid_argument(fmt::format("ConfusionHeatmap '{}': a {} x {} matrix for {} class names", title,
                                            m.num_classes(), m.num_classes(), n));
  }
  const int cell = 54, left = 190, top = 40;
  const int width = left + cell * static_cast<int>(n) + 110;  // room for the rotated labels and the title
  const int height = top + cell * static_cast<int>(n) + 100;
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it,
                 "<figure><svg class=\"heatmap\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" role=\"img\" "
                 "aria-label=\"{}\">\n",
                 width, height, width, height, HtmlEscape(title));
  fmt::format_to(it, "<text x=\"8\" y=\"22\" class=\"t\">{}{}</text>\n", HtmlEscape(title),
                 headline.empty() ? "" : " — " + HtmlEscape(headline));
  for (std::size_t r = 0; r < n; ++r) {
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" class=\"l\">{}</text>\n", left - 6,
                   top + cell * static_cast<int>(r) + cell / 2 + 4, HtmlEscape(classes[r]));
    for (std::size_t c = 0; c < n; ++c) {
      const double v = m.RowNormalised(r, c);
      const int x = left + cell * static_cast<int>(c), y = top + cell * static_cast<int>(r);
      fmt::format_to(it,
                     "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#fff\"><title>true {} → "
                     "predicted {}: {:.1f} % ({} {})</title></rect>\n",
                     x, y, cell, cell, HeatColour(v), HtmlEscape(classes[r]), HtmlEscape(classes[c]), 100 * v,
                     m.Count(r, c), HtmlEscape(unit));
      fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"v\" fill=\"{}\">{:.0f}</text>\n",
                     x + cell / 2, y + cell / 2 + 4, v > 0.5 ? "#fff" : "#222", 100 * v);
    }
  }
  for (std::size_t c = 0; c < n; ++c) {
    const int x = left + cell * static_cast<int>(c) + cell / 2, y = top + cell * static_cast<int>(n) + 8;
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" transform=\"rotate(40 {} {})\" class=\"l\">{}</text>\n", x, y, x, y,
                   HtmlEscape(classes[c]));
  }
  fmt::format_to(it,
                 "</svg><figcaption>rows: true class, columns: predicted; cells: % of the row</figcaption></figure>\n");
  return s;
}

std::string BarChart(const std::string& title, const std::vector<std::string>& labels,
                     const std::vector<BarSeries>& series, double max_value, const std::string& value_format) {
  std::size_t longest = 0;
  for (const auto& l : labels) longest = std::max(longest, l.size());
  // Room for the longest label at the 11 px label font (about 6.3 px per character).
  const int left = std::max(200, static_cast<int>(6.3 * static_cast<double>(longest)) + 14), bar = 12, gap = 8,
            plot = 380, top = 34;
  const int row = bar * static_cast<int>(std::max<std::size_t>(series.size(), 1)) + gap;
  const int width = left + plot + 80, height = top + row * static_cast<int>(labels.size()) + 30;
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it,
      "<figure><svg class=\"bars\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" role=\"img\" aria-label=\"{}\">\n",
      width, height, width, height, HtmlEscape(title));
  fmt::format_to(it, "<text x=\"8\" y=\"20\" class=\"t\">{}</text>\n", HtmlEscape(title));
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const int y0 = top + row * static_cast<int>(i);
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" class=\"l\">{}</text>\n", left - 6, y0 + row / 2,
                   HtmlEscape(labels[i]));
    for (std::size_t k = 0; k < series.size(); ++k) {
      const double v = i < series[k].values.size() ? series[k].values[i] : 0.0;
      if (!std::isfinite(v)) continue;  // no value: no bar
      const int w = static_cast<int>(std::lround(plot * std::clamp(v / max_value, 0.0, 1.0)));
      const int y = y0 + bar * static_cast<int>(k);
      fmt::dynamic_format_arg_store<fmt::format_context> args;
      args.push_back(v);
      const std::string shown = fmt::vformat(value_format, args);
      fmt::format_to(it,
                     "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"><title>{} {}: {}</title></rect>\n",
                     left, y, w, bar - 1, CategoryColour(k), HtmlEscape(labels[i]), HtmlEscape(series[k].name), shown);
      fmt::format_to(it, "<text x=\"{}\" y=\"{}\" class=\"l\">{}</text>\n", left + w + 4, y + bar - 2, shown);
    }
  }
  fmt::format_to(it, "</svg>");
  if (series.size() > 1) {
    fmt::format_to(it, "<figcaption class=\"legend\">");
    for (std::size_t k = 0; k < series.size(); ++k) {
      fmt::format_to(it, "<span><i style=\"background:{}\"></i>{}</span>", CategoryColour(k),
                     HtmlEscape(series[k].name));
    }
    fmt::format_to(it, "</figcaption>");
  }
  fmt::format_to(it, "</figure>\n");
  return s;
}

namespace {
// Round tick values (1, 2 or 5 x 10^k apart, about five of them) inside [lo, hi].
std::vector<double> NiceTicks(double lo, double hi) {
  const double raw = (hi - lo) / 5.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}
}  // namespace

std::string LineChart(const std::string& title, const std::string& x_label, const std::string& y_label,
                      const std::vector<LineSeries>& series, double y_min, double y_max, double marker_x,
                      const std::string& marker_label) {
  const auto colour = [&](std::size_t k) {
    return series[k].colour >= 0 ? static_cast<std::size_t>(series[k].colour) : k;
  };
  const int left = 56, top = 34, plot_w = 520, plot_h = 240, width = left + plot_w + 24, height = top + plot_h + 48;
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
  for (const auto& l : series)
    for (const double x : l.x) x_min = std::min(x_min, x), x_max = std::max(x_max, x);
  if (!(x_max > x_min)) x_min = 0, x_max = 1;
  if (!(y_max > y_min)) y_max = y_min + 1;
  const auto px = [&](double x) { return left + plot_w * (x - x_min) / (x_max - x_min); };
  const auto py = [&](double y) {
    return top + plot_h * (1 - (std::clamp(y, y_min, y_max) - y_min) / (y_max - y_min));
  };
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it,
      "<figure><svg class=\"lines\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" role=\"img\" aria-label=\"{}\">\n",
      width, height, width, height, HtmlEscape(title));
  fmt::format_to(it, "<text x=\"8\" y=\"20\" class=\"t\">{}</text>\n", HtmlEscape(title));
  fmt::format_to(it, "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#bbb\"/>\n", left, top,
                 plot_w, plot_h);
  for (const double v : NiceTicks(y_min, y_max)) {  // y grid and ticks
    fmt::format_to(it,
                   "<line x1=\"{}\" x2=\"{}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#eee\"/><text x=\"{}\" y=\"{:.1f}\" "
                   "text-anchor=\"end\" class=\"l\">{:.4g}</text>\n",
                   left, left + plot_w, py(v), py(v), left - 4, py(v) + 4, v);
  }
  for (const double v : NiceTicks(x_min, x_max)) {  // x ticks
    fmt::format_to(it, "<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">{:.4g}</text>\n", px(v),
                   top + plot_h + 14, v);
  }
  fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">{}</text>\n", left + plot_w / 2,
                 top + plot_h + 32, HtmlEscape(x_label));
  fmt::format_to(
      it, "<text x=\"12\" y=\"{}\" class=\"l\" transform=\"rotate(-90 12 {})\" text-anchor=\"middle\">{}</text>\n",
      top + plot_h / 2, top + plot_h / 2, HtmlEscape(y_label));
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& l = series[k];
    const std::size_t n = std::min(l.x.size(), l.y.size());
    if (l.sd.size() == n && n > 1) {
      std::string band;
      for (std::size_t i = 0; i < n; ++i) band += fmt::format("{:.1f},{:.1f} ", px(l.x[i]), py(l.y[i] + l.sd[i]));
      for (std::size_t i = n; i-- > 0;) band += fmt::format("{:.1f},{:.1f} ", px(l.x[i]), py(l.y[i] - l.sd[i]));
      fmt::format_to(it, "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"0.15\" stroke=\"none\"/>\n", band,
                     CategoryColour(colour(k)));
    }
    std::string pts;
    for (std::size_t i = 0; i < n; ++i) pts += fmt::format("{:.1f},{:.1f} ", px(l.x[i]), py(l.y[i]));
    fmt::format_to(it, "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{}/>\n", pts,
                   CategoryColour(colour(k)), l.dashed ? " stroke-dasharray=\"6 4\"" : "");
    if (l.dashed) continue;
    for (std::size_t i = 0; i < n; ++i)
      fmt::format_to(it,
                     "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"><title>{}: x = {:.4g}, y = "
                     "{:.4g}</title></circle>\n",
                     px(l.x[i]), py(l.y[i]), CategoryColour(colour(k)), HtmlEscape(l.name), l.x[i], l.y[i]);
  }
  if (std::isfinite(marker_x) && marker_x >= x_min && marker_x <= x_max) {
    fmt::format_to(
        it,
        "<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1}\" y2=\"{2}\" stroke=\"#555\" stroke-dasharray=\"4 3\"/>"
        "<text x=\"{3:.1f}\" y=\"{4}\" class=\"l\">{5}</text>\n",
        px(marker_x), top, top + plot_h, px(marker_x) + 4, top + 12, HtmlEscape(marker_label));
  }
  fmt::format_to(it, "</svg><figcaption class=\"legend\">");
  for (std::size_t k = 0; k < series.size(); ++k)
    fmt::format_to(it, "<span><i style=\"background:{}\"></i>{}</span>", CategoryColour(colour(k)),
                   HtmlEscape(series[k].name));
  fmt::format_to(it, "</figcaption></figure>\n");
  return s;
}

void WriteTextFile(const std::filesystem::path& path, const std::string& content) {
  io::WriteFileAtomically(path, content);
}

}  // namespace underfoot::eval
