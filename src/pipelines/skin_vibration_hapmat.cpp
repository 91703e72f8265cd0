// The skin-vibration descriptors and SVM on HapMat (real data, docs/skin_vibration.md).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/io/numeric_csv.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"
#include "underfoot/pipelines/skin_vibration_common.hpp"

namespace underfoot::pipelines {
namespace {

constexpr std::array<std::string_view, 5> kMaterials = {"Fabric", "Leather", "Metal", "Paper", "Wood"};
constexpr std::array<std::string_view, 7> kColumns = {"time",   "accel_x", "accel_y", "accel_z",
                                                      "gyro_x", "gyro_y",  "gyro_z"};

struct Recording {
  std::vector<std::array<double, 6>> samples;  // accel xyz, gyro xyz
  double rate_hz = 0.0;
};

// Reads one material; the clock must be regular: a step beyond 1.5 nominal steps (a gap) or a
// non-increasing time is refused naming the line, since a window across a gap is not 1 s of data.
Recording ReadMaterial(const std::filesystem::path& path) {
  const auto t = io::ReadNumericCsv(path, kColumns);
  if (t.rows < 200)
    throw std::runtime_error(
        fmt::format("{}: {} data rows, expected a recording of at least 2 s", path.string(), t.rows));
  std::array<std::size_t, 7> col{};
  for (std::size_t k = 0; k < kColumns.size(); ++k) col[k] = t.Column(kColumns[k]);
  std::vector<double> dt;
  for (std::size_t i = 1; i < t.rows; ++i) dt.push_back(t.At(i, col[0]) - t.At(i - 1, col[0]));
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double step = sorted[sorted.size() / 2];
  if (!(step > 0.0))
    throw std::runtime_error(fmt::format("{}: the median time step is {} s, expected > 0", path.string(), step));
  for (std::size_t i = 0; i < dt.size(); ++i) {
    if (!(dt[i] > 0.0)) {
      throw std::runtime_error(fmt::format("{}:{}:1: time {} does not increase (previous {})", path.string(),
                                           t.line[i + 1], t.At(i + 1, col[0]), t.At(i, col[0])));
    }
    if (dt[i] > 1.5 * step) {
      throw std::runtime_error(fmt::format("{}:{}:1: a gap of {:.4g} s in the clock (step {:.4g} s)", path.string(),
                                           t.line[i + 1], dt[i], step));
    }
  }
  Recording r;
  r.rate_hz = 1.0 / step;
  r.samples.resize(t.rows);
  for (std::size_t i = 0; i < t.rows; ++i) {
    for (std::size_t k = 0; k < 6; ++k) r.samples[i][k] = t.At(i, col[k + 1]);
  }
  return r;
}

struct Window {
  std::int32_t material = 0;
  std::size_t index = 0;  // window number within its recording
  std::size_t block = 0;
  std::vector<double> accel, both;  // full skin vectors: 1 arm (accel), 2 arms (accel, gyro)
};

std::vector<double> Describe(const Recording& r, std::size_t start, std::size_t length, std::size_t sensors) {
  std::vector<double> data(sensors * 3 * length);
  for (std::size_t s = 0; s < sensors * 3; ++s) {
    for (std::size_t i = 0; i < length; ++i) data[s * length + i] = r.samples[start + i][s];
  }
  std::vector<double> out(features::SkinDescriptorLength(sensors));
  auto ok = features::ComputeSkinDescriptors<double>(std::span<const double>(data), length,
                                                     features::SkinLayout{sensors, 1}, out);
  if (!ok) throw std::runtime_error(fmt::format("window at sample {}: {}", start, ok.error().message));
  return out;
}

}  // namespace

HapMatResults RunHapMatStudy(const std::filesystem::path& dir, const HapMatOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.blocks < 3) throw std::invalid_argument(fmt::format("HapMatOptions.blocks = {}: at least 3", o.blocks));
  if (!(o.window_s > 0.0)) throw std::invalid_argument("HapMatOptions.window_s must be > 0");
  if (!std::filesystem::is_directory(dir)) {
    throw std::runtime_error(fmt::format(
        "{}: not a directory (expected the HapMat folder, e.g. ../shared/data/hapmat_imu_texture)", dir.string()));
  }
  HapMatResults res;
  res.options = o;
  res.options.progress = nullptr;
  res.dir = dir;
  std::vector<Window> windows;
  std::size_t per_material = 0;
  for (std::size_t m = 0; m < kMaterials.size(); ++m) {
    res.materials.emplace_back(kMaterials[m]);
    const auto rec = ReadMaterial(dir / fmt::format("{}_1.csv", kMaterials[m]));
    if (m == 0) res.rate_hz = rec.rate_hz;
    if (std::abs(rec.rate_hz - res.rate_hz) > 1e-6 * res.rate_hz) {
      throw std::runtime_error(fmt::format("{}_1.csv: {} Hz, but {}_1.csv has {} Hz", kMaterials[m], rec.rate_hz,
                                           kMaterials[0], res.rate_hz));
    }
    const auto length = static_cast<std::size_t>(std::lround(o.window_s * rec.rate_hz));
    const std::size_t n = rec.samples.size() / length;
    if (n < 2 * o.blocks)
      throw std::runtime_error(fmt::format("{}_1.csv: {} windows, too few for {} blocks", kMaterials[m], n, o.blocks));
    per_material = m == 0 ? n : std::min(per_material, n);
    for (std::size_t w = 0; w < n; ++w) {
      Window win;
      win.material = static_cast<std::int32_t>(m);
      win.index = w;
      win.accel = Describe(rec, w * length, length, 1);
      win.both = Describe(rec, w * length, length, 2);
      windows.push_back(std::move(win));
    }
    if (o.progress) o.progress("HapMat: reading and describing", m + 1, kMaterials.size());
  }
  // The same number of windows per material (the shortest recording's), so the classes balance.
  std::erase_if(windows, [&](const Window& w) { return w.index >= per_material; });
  for (auto& w : windows) w.block = w.index * o.blocks / per_material;
  res.windows_per_material = per_material;

  std::vector<std::int32_t> y;
  for (const auto& w : windows) y.push_back(w.material);
  std::vector<std::vector<double>> accel, both;
  for (const auto& w : windows) accel.push_back(w.accel), both.push_back(w.both);
  const std::size_t num_classes = kMaterials.size();

  const std::size_t total = 2 * features::kSkinDescriptorSets.size();
  std::size_t done = 0;
  double best = -1.0;
  for (const std::size_t sensors : {std::size_t{1}, std::size_t{2}}) {
    const auto& full = sensors == 1 ? accel : both;
    for (const auto& set : features::kSkinDescriptorSets) {
      HapMatRow row;
      row.sensors = sensors == 1 ? "accel" : "accel+gyro";
      row.descriptor = std::string(set.name);
      const std::size_t dim = features::SkinSelectionLength(set.parts, sensors);
      eval::ConfusionMatrix confusion(num_classes);
      std::vector<double> block_acc;
      // Contiguous blocks: fold b tests block b; training drops `guard_windows` windows on each side.
      for (std::size_t b = 0; b < o.blocks; ++b) {
        std::vector<std::size_t> train, test;
        std::vector<std::size_t> inner_fold;
        std::size_t first = per_material, last = 0;
        for (const auto& w : windows) {
          if (w.block == b) first = std::min(first, w.index), last = std::max(last, w.index);
        }
        for (std::size_t i = 0; i < windows.size(); ++i) {
          const auto& w = windows[i];
          if (w.block == b) {
            test.push_back(i);
          } else if (w.index + o.guard_windows < first || w.index > last + o.guard_windows) {
            train.push_back(i);
            inner_fold.push_back(w.block < b ? w.block : w.block - 1);
          }
        }
        const auto y_train = skin::GatherLabels(y, train);
        const auto r = skin::SearchFitPredict(skin::SelectRows(full, train, sensors, set.parts), y_train,
                                              skin::SelectRows(full, test, sensors, set.parts), dim, num_classes,
                                              o.grid, {inner_fold}, o.seed + b, o.threads);
        std::size_t correct = 0;
        for (std::size_t k = 0; k < test.size(); ++k) {
          confusion.Add(y[test[k]], r.predicted[k]);
          correct += r.predicted[k] == y[test[k]] ? 1 : 0;
        }
        block_acc.push_back(100.0 * static_cast<double>(correct) / static_cast<double>(test.size()));
      }
      const auto a = skin::MeanAndSd(block_acc);
      row.block_accuracy = a.mean;
      row.block_sd = a.sd;
      // The leaky comparison: stratified random folds over all windows, neighbours on both sides.
      {
        const auto outer = eval::RepeatedStratifiedFolds(y, o.blocks, 1, o.seed ^ 0x5EEDULL)[0];
        std::size_t correct = 0;
        for (std::size_t f = 0; f < o.blocks; ++f) {
          std::vector<std::size_t> train, test;
          for (std::size_t i = 0; i < windows.size(); ++i) (outer[i] == f ? test : train).push_back(i);
          const auto y_train = skin::GatherLabels(y, train);
          const auto inner = eval::RepeatedStratifiedFolds(y_train, o.blocks - 1, 1, o.seed + 17 * f);
          const auto r = skin::SearchFitPredict(skin::SelectRows(full, train, sensors, set.parts), y_train,
                                                skin::SelectRows(full, test, sensors, set.parts), dim, num_classes,
                                                o.grid, inner, o.seed + f, o.threads);
          for (std::size_t k = 0; k < test.size(); ++k) correct += r.predicted[k] == y[test[k]] ? 1 : 0;
        }
        row.shuffled_accuracy = 100.0 * static_cast<double>(correct) / static_cast<double>(windows.size());
      }
      if (row.block_accuracy > best) {
        best = row.block_accuracy;
        res.best_confusion = confusion;
        res.best_label = row.sensors + ", " + row.descriptor;
      }
      res.rows.push_back(std::move(row));
      if (o.progress) o.progress("HapMat: block-split SVM per descriptor set", ++done, total);
    }
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace underfoot::pipelines
