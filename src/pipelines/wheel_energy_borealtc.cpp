#include "underfoot/pipelines/wheel_energy_borealtc.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/least_squares.hpp"
#include "underfoot/eval/folds.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/features/energy_coefficient.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/pipelines/recipe_data.hpp"

namespace underfoot::pipelines {
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxSurfaces = 8;
constexpr std::size_t kMaxEnergyWindow = 64;
using Classifier = models::SurfaceMembershipClassifier<SpeedPolynomialModel, kMaxSurfaces>;

std::string Shown(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7f) {
      out += fmt::format("\\x{:02x}", u);
    } else {
      out += c;
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

std::string RatioText(double rho) { return std::isinf(rho) ? std::string("inf") : fmt::format("{:g}", rho); }

}  // namespace

const char* SpeedVariableName(BorealSpeedVariable v) {
  switch (v) {
    case BorealSpeedVariable::kMeanAbsSideSpeed:
      return "mean_abs_side_speed";
    case BorealSpeedVariable::kAbsForwardSpeed:
      return "abs_forward_speed";
  }
  return "?";
}

core::Expected<SpeedPolynomialModel> FitSpeedPolynomialModel(std::span<const double> v, std::span<const double> ke,
                                                             std::size_t degree, double range) {
  if (v.size() != ke.size()) return core::Error{"speed polynomial model: v and K_e differ in size"};
  if (degree > models::kMaxPolynomialDegree)
    return core::Error{"speed polynomial model: degree must be <= kMaxPolynomialDegree"};
  if (!(std::isfinite(range) && range > 0.0)) return core::Error{"speed polynomial model: range must be > 0"};
  if (v.size() < degree + 1) return core::Error{"speed polynomial model: fewer samples than degree + 1"};
  SpeedPolynomialModel m;
  m.degree = degree;
  m.range = range;
  core::GivensLeastSquares<models::kMaxPolynomialDegree + 1> ls(degree + 1);
  std::array<double, models::kMaxPolynomialDegree + 1> row{};
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || !std::isfinite(ke[i]))
      return core::Error{"speed polynomial model: a sample is not finite"};
    const double t = m.Scaled(v[i]);
    double p = 1.0;
    for (std::size_t j = 0; j <= degree; ++j, p *= t) row[j] = p;
    ls.AddRow(std::span<const double>(row.data(), degree + 1), ke[i]);
  }
  if (!ls.Solve(std::span<double>(m.coefficients.data(), degree + 1)))
    return core::Error{"speed polynomial model: the design matrix is rank-deficient (too few distinct speeds)"};
  return m;
}

double SpeedBinnedResidualStd(const SpeedPolynomialModel& model, std::span<const double> v, std::span<const double> ke,
                              double bin_width, std::size_t min_bin_samples) {
  std::vector<core::CompensatedSum> sq;
  std::vector<std::size_t> count;
  core::CompensatedSum all;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double r = ke[i] - model.Evaluate(v[i]);
    const auto b = static_cast<std::size_t>(std::max(0.0, std::floor(v[i] / bin_width)));
    if (b >= sq.size()) {
      sq.resize(b + 1);
      count.resize(b + 1, 0);
    }
    sq[b].Add(r * r);
    ++count[b];
    all.Add(r * r);
  }
  core::CompensatedSum total;
  std::size_t bins = 0;
  for (std::size_t b = 0; b < sq.size(); ++b) {
    if (count[b] < std::max<std::size_t>(min_bin_samples, 1)) continue;
    total.Add(std::sqrt(sq[b].Value() / static_cast<double>(count[b])));
    ++bins;
  }
  if (bins == 0) return v.empty() ? 0.0 : std::sqrt(all.Value() / static_cast<double>(v.size()));
  return total.Value() / static_cast<double>(bins);
}

BorealRun ReadBorealRun(const fs::path& file, const std::vector<std::string>& classes) {
  // The recipe's source block reads the file: the same checks and messages as any recipe stream.
  StreamSpec spec;
  spec.name = "wheels";
  spec.time_column = "time";
  spec.channels = {"curL", "curR", "velL", "velR"};
  const std::string terrain = "terrain";
  bool has_terrain = false;
  StreamTable t = ReadStreamTable(file, spec, &terrain, has_terrain);
  BorealRun run;
  run.time = std::move(t.time);
  run.cur_l = std::move(t.columns[0]);
  run.cur_r = std::move(t.columns[1]);
  run.vel_l = std::move(t.columns[2]);
  run.vel_r = std::move(t.columns[3]);
  if (has_terrain) {
    run.sample_label.reserve(t.labels.size());
    for (std::size_t i = 0; i < t.labels.size(); ++i) {
      std::int32_t label = -1;
      if (!t.labels[i].empty()) {
        const auto it = std::find(classes.begin(), classes.end(), t.labels[i]);
        if (it == classes.end())
          throw DataError(fmt::format("{}:{}: column terrain: \"{}\" is not one of the classes", file.string(),
                                      t.lines[i], Shown(t.labels[i])));
        label = static_cast<std::int32_t>(it - classes.begin());
      }
      run.sample_label.push_back(label);
    }
  }
  return run;
}

BorealEnergySamples ComputeBorealEnergy(const BorealRun& run, BorealSpeedVariable variable, double resistance_ratio,
                                        double nominal_current, std::size_t energy_window, double standstill_speed) {
  features::EnergyCoefficientConfig config;
  config.num_motors = 2;
  config.nominal_current = nominal_current;
  config.window_length = energy_window <= 1 ? 1 : energy_window;
  if (std::isinf(resistance_ratio)) {
    config.resistance = 1.0;
    config.back_emf_constant = 1e-12;
  } else {
    config.resistance = resistance_ratio;
    config.back_emf_constant = 1.0;
  }
  auto stream = features::EnergyCoefficientStream<double, 2, kMaxEnergyWindow>::Make(config);
  if (!stream) throw std::invalid_argument(fmt::format("wheel energy (BorealTC): {}", stream.error().message));
  const std::size_t n = run.time.size();
  const std::size_t w = config.window_length;
  BorealEnergySamples out;
  out.ke.resize(n);
  out.v.resize(n);
  out.moving.resize(n);
  std::vector<double> raw_v(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::array<double, 2> cur = {run.cur_l[k], run.cur_r[k]};
    const std::array<double, 2> vel = {run.vel_l[k], run.vel_r[k]};
    out.ke[k] = stream->Step(cur, vel);
    const double mean_abs = 0.5 * (std::fabs(vel[0]) + std::fabs(vel[1]));
    raw_v[k] = variable == BorealSpeedVariable::kMeanAbsSideSpeed ? mean_abs : 0.5 * std::fabs(vel[0] + vel[1]);
    if (w == 1) {
      out.v[k] = raw_v[k];
    } else {
      core::CompensatedSum s;
      for (std::size_t j = k + 1 > w ? k + 1 - w : 0; j <= k; ++j) s.Add(raw_v[j]);
      out.v[k] = s.Value() / static_cast<double>(std::min(w, k + 1));
    }
    out.moving[k] = mean_abs >= standstill_speed ? 1 : 0;
  }
  return out;
}

nlohmann::json BorealEnergyConfig::ToJson() const {
  nlohmann::json j;
  j["variable"] = SpeedVariableName(variable);
  if (std::isinf(resistance_ratio)) {
    j["resistance_ratio"] = "inf";
  } else {
    j["resistance_ratio"] = resistance_ratio;
  }
  j["energy_window"] = energy_window;
  j["degree"] = degree;
  j["memory"] = memory;
  return j;
}

std::string BorealEnergyConfig::Describe() const {
  return fmt::format("v = {}, R/C_e = {}, N = {}, degree {}, a = {:g}", SpeedVariableName(variable),
                     RatioText(resistance_ratio), energy_window, degree, memory);
}

double BorealEnergyResult::PlainAccuracyAllSamples() const {
  std::size_t c = 0;
  for (std::size_t k = 0; k < plain.num_classes(); ++k) c += plain.Count(k, k);
  return samples == 0 ? 0.0 : static_cast<double>(c) / static_cast<double>(samples);
}

double BorealEnergyResult::MemoryAccuracyAllSamples() const {
  std::size_t c = 0;
  for (std::size_t k = 0; k < with_memory.num_classes(); ++k) c += with_memory.Count(k, k);
  return samples == 0 ? 0.0 : static_cast<double>(c) / static_cast<double>(samples);
}

namespace {

/// The per-run energy samples for every (variable, rho) candidate.
struct FeatureCache {
  std::vector<std::vector<BorealEnergySamples>> runs;  // [form][run], form = (variable, rho, window)
  std::vector<BorealEnergySamples> mixed;              // [form]
};

struct Fitted {
  std::vector<SpeedPolynomialModel> models;
  std::vector<double> sigma;
  std::vector<std::size_t> samples;
};

struct Setting {
  std::size_t var = 0, rho = 0, win = 0, deg = 0;  // indices into the option lists
};

class Study {
 public:
  Study(const std::vector<BorealRun>& runs, const BorealEnergyOptions& o) : runs_(runs), o_(o) {
    C_ = o.classes.size();
    memory_.push_back(1.0);
    for (const double a : o.memory_coefficients) {
      if (!(a > 0.0 && a < 1.0))
        throw std::invalid_argument("wheel energy (BorealTC): memory coefficients must be in (0, 1)");
      memory_.push_back(a);
    }
    for (std::size_t v = 0; v < o.variables.size(); ++v)
      for (std::size_t r = 0; r < o.resistance_ratios.size(); ++r)
        for (std::size_t w = 0; w < o.energy_windows.size(); ++w)
          for (std::size_t d = 0; d < o.degrees.size(); ++d) settings_.push_back({v, r, w, d});
  }

  [[nodiscard]] const std::vector<double>& memory() const { return memory_; }
  [[nodiscard]] const std::vector<Setting>& settings() const { return settings_; }

  void BuildCache(const BorealRun* mixed) {
    cache_.runs.clear();
    cache_.mixed.clear();
    for (const auto variable : o_.variables) {
      for (const double rho : o_.resistance_ratios) {
        for (const std::size_t window : o_.energy_windows) {
          std::vector<BorealEnergySamples> per_run;
          per_run.reserve(runs_.size());
          for (const auto& r : runs_)
            per_run.push_back(ComputeBorealEnergy(r, variable, rho, o_.nominal_current, window, o_.standstill_speed));
          cache_.runs.push_back(std::move(per_run));
          cache_.mixed.push_back(mixed == nullptr ? BorealEnergySamples{}
                                                  : ComputeBorealEnergy(*mixed, variable, rho, o_.nominal_current,
                                                                        window, o_.standstill_speed));
        }
      }
    }
  }

  [[nodiscard]] BorealEnergyConfig ConfigOf(const Setting& s, double a) const {
    return {o_.variables[s.var], o_.resistance_ratios[s.rho], o_.energy_windows[s.win], o_.degrees[s.deg], a};
  }

  [[nodiscard]] std::size_t Form(const Setting& s) const {
    return (s.var * o_.resistance_ratios.size() + s.rho) * o_.energy_windows.size() + s.win;
  }
  [[nodiscard]] const BorealEnergySamples& Samples(const Setting& s, std::size_t run) const {
    return cache_.runs[Form(s)][run];
  }
  [[nodiscard]] const BorealEnergySamples& MixedSamples(const Setting& s) const { return cache_.mixed[Form(s)]; }

  /// Per class, f_s(v) and sigma_s from the moving samples of `train`.
  [[nodiscard]] Fitted Fit(const Setting& s, const std::vector<std::size_t>& train, const std::string& where) const {
    std::vector<std::vector<double>> v(C_), ke(C_);
    for (const std::size_t r : train) {
      const auto& e = Samples(s, r);
      const auto c = static_cast<std::size_t>(runs_[r].label);
      for (std::size_t k = 0; k < e.ke.size(); ++k) {
        if (!e.moving[k]) continue;
        v[c].push_back(e.v[k]);
        ke[c].push_back(e.ke[k]);
      }
    }
    Fitted f;
    for (std::size_t c = 0; c < C_; ++c) {
      if (v[c].empty())
        throw DataError(fmt::format("wheel energy (BorealTC), {}: class {} has no moving sample in the training runs",
                                    where, o_.classes[c]));
      auto m = FitSpeedPolynomialModel(v[c], ke[c], o_.degrees[s.deg], o_.speed_range);
      if (!m)
        throw DataError(
            fmt::format("wheel energy (BorealTC), {}: class {}: {}", where, o_.classes[c], m.error().message));
      if (o_.clamp_to_fitted_speeds) {
        std::vector<double> sorted = v[c];
        std::sort(sorted.begin(), sorted.end());
        const double last = static_cast<double>(sorted.size() - 1);
        m->v_low = sorted[static_cast<std::size_t>(std::floor(o_.clamp_quantile * last))];
        m->v_high = sorted[static_cast<std::size_t>(std::ceil((1.0 - o_.clamp_quantile) * last))];
      }
      double sigma = SpeedBinnedResidualStd(*m, v[c], ke[c], o_.residual_bin_width, o_.residual_min_bin_samples);
      if (!(sigma > 1e-9)) sigma = 1e-9;  // a perfect fit (synthetic data): keep the pdf finite
      f.models.push_back(*m);
      f.sigma.push_back(sigma);
      f.samples.push_back(v[c].size());
    }
    return f;
  }

  /// Labels of one run for each memory coefficient in `as` (-1 = standstill, unclassified). The
  /// memberships p are computed once per sample (Classifier::Membership), and each a runs the
  /// classifier's own memory arithmetic (Step: EmaSmoother, renormalised, argmax); a test checks
  /// that this equals Step.
  [[nodiscard]] std::vector<std::vector<std::int32_t>> Classify(const Fitted& f, const BorealEnergySamples& e,
                                                                const std::vector<double>& as) const {
    auto clf = Classifier::Make(f.models, f.sigma, {.alpha = 1.0});
    if (!clf) throw std::logic_error(clf.error().message);
    std::vector<models::EmaSmoother<kMaxSurfaces>> ema;
    for (const double a : as) ema.push_back(*models::EmaSmoother<kMaxSurfaces>::Make(C_, {.alpha = a}));
    std::vector<std::vector<std::int32_t>> out(as.size(), std::vector<std::int32_t>(e.ke.size(), -1));
    std::array<double, kMaxSurfaces> p{}, m{};
    for (std::size_t k = 0; k < e.ke.size(); ++k) {
      if (!e.moving[k]) continue;
      const std::int32_t raw = clf->Membership(e.ke[k], e.v[k], std::span<double>(p.data(), C_));
      for (std::size_t i = 0; i < as.size(); ++i) {
        if (as[i] == 1.0) {
          out[i][k] = raw;
          continue;
        }
        ema[i].Step(std::span<const double>(p.data(), C_), std::span<double>(m.data(), C_));
        double total = 0.0;
        for (std::size_t s = 0; s < C_; ++s) total += m[s];
        for (std::size_t s = 0; s < C_; ++s) m[s] /= total;
        std::size_t best = 0;
        for (std::size_t s = 1; s < C_; ++s)
          if (m[s] > m[best]) best = s;
        out[i][k] = static_cast<std::int32_t>(best);
      }
    }
    return out;
  }

  /// Correct and classified counts of `test` under the models fitted on `train`, per a in memory().
  void Score(const Setting& s, const std::vector<std::size_t>& train, const std::vector<std::size_t>& test,
             const std::string& where, std::vector<std::size_t>& correct, std::size_t& total) const {
    const Fitted f = Fit(s, train, where);
    correct.assign(memory_.size(), 0);
    total = 0;
    for (const std::size_t r : test) {
      const auto labels = Classify(f, Samples(s, r), memory_);
      for (std::size_t i = 0; i < memory_.size(); ++i)
        for (const auto l : labels[i]) correct[i] += l == runs_[r].label ? 1 : 0;
      for (const auto l : labels[0]) total += l >= 0 ? 1 : 0;
    }
  }

  struct Choice {
    Setting plain;
    double plain_accuracy = 0.0;
    std::vector<Setting> per_memory;          // best setting for each a in memory()
    std::vector<double> per_memory_accuracy;  // its inner accuracy
    std::size_t memory_index = 0;             // the chosen a among memory()[1..] (0 when there is none)
  };

  /// Inner grouped cross-validation on `runs` (indices into runs_): the best setting per a.
  [[nodiscard]] Choice Choose(const std::vector<std::size_t>& pool, std::size_t folds, std::uint64_t seed,
                              const std::string& where) const {
    std::vector<std::int32_t> labels;
    std::vector<std::size_t> sizes;
    for (const std::size_t r : pool) {
      labels.push_back(runs_[r].label);
      sizes.push_back(runs_[r].time.size());
    }
    const auto fold = eval::BalancedGroupFolds(labels, sizes, folds, seed);
    std::vector<std::vector<double>> acc(settings_.size(), std::vector<double>(memory_.size(), 0.0));
    for (std::size_t si = 0; si < settings_.size(); ++si) {
      std::vector<std::size_t> correct_sum(memory_.size(), 0);
      std::size_t total_sum = 0;
      for (std::size_t k = 0; k < folds; ++k) {
        std::vector<std::size_t> train, test;
        for (std::size_t i = 0; i < pool.size(); ++i) (fold[i] == k ? test : train).push_back(pool[i]);
        if (test.empty()) continue;
        std::vector<std::size_t> correct;
        std::size_t total = 0;
        Score(settings_[si], train, test, fmt::format("{}, inner fold {}", where, k + 1), correct, total);
        for (std::size_t i = 0; i < memory_.size(); ++i) correct_sum[i] += correct[i];
        total_sum += total;
      }
      for (std::size_t i = 0; i < memory_.size(); ++i)
        acc[si][i] = total_sum == 0 ? 0.0 : static_cast<double>(correct_sum[i]) / static_cast<double>(total_sum);
    }
    Choice c;
    c.per_memory.resize(memory_.size());
    c.per_memory_accuracy.assign(memory_.size(), -1.0);
    for (std::size_t i = 0; i < memory_.size(); ++i) {
      for (std::size_t si = 0; si < settings_.size(); ++si) {
        if (acc[si][i] > c.per_memory_accuracy[i]) {  // ties: the first setting in list order
          c.per_memory_accuracy[i] = acc[si][i];
          c.per_memory[i] = settings_[si];
        }
      }
    }
    c.plain = c.per_memory[0];
    c.plain_accuracy = c.per_memory_accuracy[0];
    for (std::size_t i = 1; i < memory_.size(); ++i)
      if (c.memory_index == 0 || c.per_memory_accuracy[i] > c.per_memory_accuracy[c.memory_index]) c.memory_index = i;
    return c;
  }

 private:
  const std::vector<BorealRun>& runs_;
  const BorealEnergyOptions& o_;
  std::size_t C_ = 0;
  std::vector<double> memory_;
  std::vector<Setting> settings_;
  FeatureCache cache_;
};

BorealSurfaceCurve MakeCurve(const std::string& terrain, const SpeedPolynomialModel& m, double sigma,
                             std::size_t samples, const std::vector<double>& v, const std::vector<double>& ke,
                             const BorealEnergyOptions& o) {
  BorealSurfaceCurve c;
  c.terrain = terrain;
  c.model = m;
  c.sigma = sigma;
  c.samples = samples;
  std::vector<core::CompensatedSum> sum, sq;
  std::vector<std::size_t> count;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto b = static_cast<std::size_t>(std::max(0.0, std::floor(v[i] / o.residual_bin_width)));
    if (b >= sum.size()) {
      sum.resize(b + 1);
      sq.resize(b + 1);
      count.resize(b + 1, 0);
    }
    sum[b].Add(ke[i]);
    ++count[b];
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto b = static_cast<std::size_t>(std::max(0.0, std::floor(v[i] / o.residual_bin_width)));
    const double d = ke[i] - sum[b].Value() / static_cast<double>(count[b]);
    sq[b].Add(d * d);
  }
  for (std::size_t b = 0; b < sum.size(); ++b) {
    if (count[b] < std::max<std::size_t>(o.residual_min_bin_samples, 1)) continue;
    const double n = static_cast<double>(count[b]);
    c.bin_centre.push_back((static_cast<double>(b) + 0.5) * o.residual_bin_width);
    c.bin_mean.push_back(sum[b].Value() / n);
    c.bin_sd.push_back(std::sqrt(sq[b].Value() / n));
    c.bin_count.push_back(count[b]);
  }
  return c;
}

std::vector<std::string> ListRunFiles(const fs::path& dir) {
  // Names pro_<id>.csv with <id> of [A-Za-z0-9_-]+ (no std::regex: GCC 12 reports a false
  // maybe-uninitialized inside <regex> under the sanitizer build's -O2).
  constexpr std::string_view kPrefix = "pro_", kSuffix = ".csv";
  std::vector<std::string> ids;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.size() <= kPrefix.size() + kSuffix.size() || !name.starts_with(kPrefix) || !name.ends_with(kSuffix))
      continue;
    const std::string id = name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
    if (std::all_of(id.begin(), id.end(), [](char ch) {
          return std::isalnum(static_cast<unsigned char>(ch)) != 0 || ch == '_' || ch == '-';
        }))
      ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace

BorealEnergyResult RunBorealEnergyStudy(const fs::path& data_dir, const BorealEnergyOptions& options,
                                        const std::function<void(std::string_view)>& progress) {
  if (!fs::is_directory(data_dir)) throw DataError(fmt::format("{}: no such data directory", data_dir.string()));
  std::vector<BorealRun> runs;
  for (std::size_t c = 0; c < options.classes.size(); ++c) {
    const fs::path dir = data_dir / options.classes[c];
    if (!fs::is_directory(dir)) throw DataError(fmt::format("{}: missing class folder", dir.string()));
    const auto ids = ListRunFiles(dir);
    if (ids.empty()) throw DataError(fmt::format("{}: no pro_XX.csv run", dir.string()));
    for (const auto& id : ids) {
      BorealRun r = ReadBorealRun(dir / ("pro_" + id + ".csv"), options.classes);
      r.folder = options.classes[c];
      r.id = id;
      r.name = r.folder + "/" + id;
      r.label = static_cast<std::int32_t>(c);
      r.sample_label.clear();  // a class folder's runs are labelled by the folder
      runs.push_back(std::move(r));
    }
  }
  std::optional<BorealRun> mixed;
  const fs::path mixed_file = data_dir / options.mixed_folder / ("pro_" + options.mixed_run + ".csv");
  if (options.mixed && fs::is_regular_file(mixed_file)) {
    mixed = ReadBorealRun(mixed_file, options.classes);
    mixed->folder = options.mixed_folder;
    mixed->id = options.mixed_run;
    mixed->name = options.mixed_folder + "/" + options.mixed_run;
    if (mixed->sample_label.empty())
      throw DataError(fmt::format("{}:1: the mixed run has no \"terrain\" column", mixed_file.string()));
  }
  if (progress)
    progress(fmt::format("wheel energy (BorealTC): read {} runs{}", runs.size(), mixed ? " + the mixed run" : ""));
  return RunBorealEnergyStudy(runs, mixed ? &*mixed : nullptr, options, progress);
}

BorealEnergyResult RunBorealEnergyStudy(const std::vector<BorealRun>& runs, const BorealRun* mixed,
                                        const BorealEnergyOptions& options,
                                        const std::function<void(std::string_view)>& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  const std::size_t C = options.classes.size();
  if (C < 2 || C > kMaxSurfaces) throw std::invalid_argument("wheel energy (BorealTC): 2..8 classes are supported");
  if (options.variables.empty() || options.resistance_ratios.empty() || options.degrees.empty())
    throw std::invalid_argument("wheel energy (BorealTC): every candidate list needs at least one entry");
  if (options.energy_windows.empty())
    throw std::invalid_argument("wheel energy (BorealTC): energy_windows needs an entry");
  for (const std::size_t w : options.energy_windows)
    if (w < 1 || w > kMaxEnergyWindow)
      throw std::invalid_argument("wheel energy (BorealTC): energy windows must be in 1..64");
  if (options.folds < 2 || options.inner_folds < 2)
    throw std::invalid_argument("wheel energy (BorealTC): folds must be >= 2");
  if (!(options.clamp_quantile >= 0.0 && options.clamp_quantile < 0.5))
    throw std::invalid_argument("wheel energy (BorealTC): clamp_quantile must be in [0, 0.5)");
  for (const double rho : options.resistance_ratios)
    if (!(rho >= 0.0))
      throw std::invalid_argument("wheel energy (BorealTC): resistance ratios must be >= 0 (inf allowed)");
  for (const auto& r : runs) {
    if (r.label < 0 || static_cast<std::size_t>(r.label) >= C)
      throw std::invalid_argument(fmt::format("wheel energy (BorealTC): run {} has no class", r.name));
  }
  for (std::size_t c = 0; c < C; ++c) {
    const auto n = std::count_if(runs.begin(), runs.end(),
                                 [&](const BorealRun& r) { return r.label == static_cast<std::int32_t>(c); });
    if (static_cast<std::size_t>(n) < 2)
      throw DataError(fmt::format("wheel energy (BorealTC): class {} has {} runs; grouped folds need at least 2",
                                  options.classes[c], n));
  }

  Study study(runs, options);
  study.BuildCache(mixed);
  BorealEnergyResult res;
  res.classes = options.classes;
  res.options = options;
  res.runs = runs.size();
  res.memory_values = study.memory();
  res.plain = eval::ConfusionMatrix(C);
  res.with_memory = eval::ConfusionMatrix(C);
  res.class_samples.assign(C, 0);
  const std::size_t A = study.memory().size();
  std::vector<std::size_t> by_memory_correct(A, 0);
  std::size_t by_memory_total = 0, baseline_correct = 0, baseline_total = 0;

  std::vector<std::int32_t> labels;
  std::vector<std::size_t> sizes;
  for (const auto& r : runs) {
    labels.push_back(r.label);
    sizes.push_back(r.time.size());
    res.samples += r.time.size();
  }
  const auto fold = eval::BalancedGroupFolds(labels, sizes, options.folds, options.seed);
  res.run_results.resize(runs.size());
  const std::size_t K = options.folds;
  std::vector<std::vector<std::size_t>> grid_correct(study.settings().size(), std::vector<std::size_t>(A, 0));
  std::vector<std::size_t> grid_total(study.settings().size(), 0);

  for (std::size_t k = 0; k < K; ++k) {
    std::vector<std::size_t> train, test;
    for (std::size_t r = 0; r < runs.size(); ++r) (fold[r] == k ? test : train).push_back(r);
    BorealFoldResult fr;
    for (const auto r : test) fr.test_runs.push_back(runs[r].name);
    if (test.empty()) {
      res.folds.push_back(fr);
      continue;
    }
    const std::string where = fmt::format("fold {}", k + 1);
    if (progress) progress(fmt::format("wheel energy (BorealTC): {} of {}, inner cross-validation", where, K));
    const auto choice = study.Choose(train, options.inner_folds, options.seed + 1000 + k, where);
    fr.plain = study.ConfigOf(choice.plain, 1.0);
    fr.inner_plain_accuracy = choice.plain_accuracy;
    const std::size_t mi = choice.memory_index;
    fr.with_memory = study.ConfigOf(choice.per_memory[mi], study.memory()[mi]);
    fr.inner_memory_accuracy = choice.per_memory_accuracy[mi];

    // The chosen plain and memory models on the test runs.
    const Fitted plain_fit = study.Fit(choice.plain, train, where);
    const Fitted memory_fit = study.Fit(choice.per_memory[mi], train, where);
    std::size_t fold_plain_correct = 0, fold_memory_correct = 0, fold_total = 0;
    for (const std::size_t r : test) {
      auto& rr = res.run_results[r];
      rr.name = runs[r].name;
      rr.label = runs[r].label;
      rr.fold = k;
      rr.samples = runs[r].time.size();
      const auto p = study.Classify(plain_fit, study.Samples(choice.plain, r), {1.0});
      const auto m = study.Classify(memory_fit, study.Samples(choice.per_memory[mi], r), {study.memory()[mi]});
      for (std::size_t i = 0; i < p[0].size(); ++i) {
        if (p[0][i] < 0) {
          ++rr.standstill;
          continue;
        }
        res.plain.Add(runs[r].label, p[0][i]);
        res.with_memory.Add(runs[r].label, m[0][i]);
        rr.correct_plain += p[0][i] == runs[r].label ? 1 : 0;
        rr.correct_memory += m[0][i] == runs[r].label ? 1 : 0;
        ++res.class_samples[static_cast<std::size_t>(runs[r].label)];
      }
      res.standstill += rr.standstill;
      fold_plain_correct += rr.correct_plain;
      fold_memory_correct += rr.correct_memory;
      fold_total += rr.samples - rr.standstill;
    }
    fr.test_samples = fold_total;
    fr.plain_accuracy =
        fold_total == 0 ? 0.0 : static_cast<double>(fold_plain_correct) / static_cast<double>(fold_total);
    fr.memory_accuracy =
        fold_total == 0 ? 0.0 : static_cast<double>(fold_memory_correct) / static_cast<double>(fold_total);

    // Accuracy per fixed a (the setting chosen by the inner CV for that a).
    for (std::size_t i = 0; i < A; ++i) {
      std::vector<std::size_t> correct;
      std::size_t total = 0;
      study.Score(choice.per_memory[i], train, test, where, correct, total);
      by_memory_correct[i] += correct[i];
      if (i == 0) by_memory_total += total;
    }

    // Majority-class baseline: the most frequent class among the training runs' classified samples.
    std::vector<std::size_t> train_count(C, 0);
    for (const std::size_t r : train) {
      const auto& e = study.Samples(choice.plain, r);
      for (const auto mv : e.moving) train_count[static_cast<std::size_t>(runs[r].label)] += mv;
    }
    const auto majority =
        static_cast<std::int32_t>(std::max_element(train_count.begin(), train_count.end()) - train_count.begin());
    for (const std::size_t r : test) {
      const std::size_t moving = runs[r].time.size() - res.run_results[r].standstill;
      baseline_total += moving;
      if (runs[r].label == majority) baseline_correct += moving;
    }

    if (options.full_grid) {
      if (progress) progress(fmt::format("wheel energy (BorealTC): {} of {}, the fixed-configuration grid", where, K));
      for (std::size_t si = 0; si < study.settings().size(); ++si) {
        std::vector<std::size_t> correct;
        std::size_t total = 0;
        study.Score(study.settings()[si], train, test, where, correct, total);
        for (std::size_t i = 0; i < A; ++i) grid_correct[si][i] += correct[i];
        grid_total[si] += total;
      }
    }
    res.folds.push_back(fr);
  }
  res.baseline_accuracy =
      baseline_total == 0 ? 0.0 : static_cast<double>(baseline_correct) / static_cast<double>(baseline_total);
  if (res.classified() > 0)
    res.largest_class_share =
        static_cast<double>(*std::max_element(res.class_samples.begin(), res.class_samples.end())) /
        static_cast<double>(res.classified());
  for (std::size_t i = 0; i < A; ++i)
    res.accuracy_by_memory.push_back(
        by_memory_total == 0 ? 0.0 : static_cast<double>(by_memory_correct[i]) / static_cast<double>(by_memory_total));
  if (options.full_grid) {
    for (std::size_t si = 0; si < study.settings().size(); ++si) {
      BorealGridRow row;
      row.config = study.ConfigOf(study.settings()[si], 1.0);
      for (std::size_t i = 0; i < A; ++i)
        row.accuracy.push_back(
            grid_total[si] == 0 ? 0.0 : static_cast<double>(grid_correct[si][i]) / static_cast<double>(grid_total[si]));
      res.grid.push_back(std::move(row));
    }
  }

  // Final models: the inner CV over every labelled run, fitted on all of them.
  if (progress) progress("wheel energy (BorealTC): final models on every run");
  std::vector<std::size_t> all(runs.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  const auto choice = study.Choose(all, options.folds, options.seed + 2000, "final models");
  const std::size_t mi = choice.memory_index;
  res.final_plain_config = study.ConfigOf(choice.plain, 1.0);
  res.final_config = study.ConfigOf(choice.per_memory[mi], study.memory()[mi]);
  const Fitted final_fit = study.Fit(choice.per_memory[mi], all, "final models");
  for (std::size_t c = 0; c < C; ++c) {
    std::vector<double> v, ke;
    for (const std::size_t r : all) {
      if (runs[r].label != static_cast<std::int32_t>(c)) continue;
      const auto& e = study.Samples(choice.per_memory[mi], r);
      for (std::size_t k = 0; k < e.ke.size(); ++k) {
        if (!e.moving[k]) continue;
        v.push_back(e.v[k]);
        ke.push_back(e.ke[k]);
      }
    }
    res.curves.push_back(
        MakeCurve(options.classes[c], final_fit.models[c], final_fit.sigma[c], final_fit.samples[c], v, ke, options));
  }
  if (mixed != nullptr) {
    auto& mx = res.mixed;
    mx.present = true;
    mx.run = mixed->name;
    mx.samples = mixed->time.size();
    mx.time_s = mixed->time;
    mx.truth = mixed->sample_label;
    mx.truth.resize(mx.samples, -1);
    const Fitted plain_fit = study.Fit(choice.plain, all, "final models");
    mx.plain = study.Classify(plain_fit, study.MixedSamples(choice.plain), {1.0})[0];
    mx.with_memory = study.Classify(final_fit, study.MixedSamples(choice.per_memory[mi]), {study.memory()[mi]})[0];
    for (std::size_t k = 0; k < mx.samples; ++k) {
      if (mx.plain[k] < 0) {
        ++mx.standstill;
        continue;
      }
      if (mx.truth[k] < 0) continue;
      ++mx.labelled;
      mx.correct_plain += mx.plain[k] == mx.truth[k] ? 1 : 0;
      mx.correct_memory += mx.with_memory[k] == mx.truth[k] ? 1 : 0;
    }
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

nlohmann::json BorealEnergyResult::ToJson() const {
  nlohmann::json j;
  j["method"] = "wheel_energy_borealtc";
  j["classes"] = classes;
  j["runs"] = runs;
  j["samples"] = samples;
  j["standstill_unclassified"] = standstill;
  j["classified"] = classified();
  j["protocol"] =
      fmt::format("{} folds grouped by run (BalancedGroupFolds, seed {}), choices by {}-fold inner grouped CV",
                  options.folds, options.seed, options.inner_folds);
  const auto per_class = [&](const eval::ConfusionMatrix& m) {
    nlohmann::json pc = nlohmann::json::array();
    for (std::size_t c = 0; c < classes.size(); ++c)
      pc.push_back({{"class", classes[c]},
                    {"precision", m.Precision(c)},
                    {"recall", m.Recall(c)},
                    {"f1", m.F1(c)},
                    {"support", m.Support(c)}});
    return pc;
  };
  const auto matrix = [&](const eval::ConfusionMatrix& m) {
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t t = 0; t < m.num_classes(); ++t) {
      std::vector<std::size_t> row;
      for (std::size_t p = 0; p < m.num_classes(); ++p) row.push_back(m.Count(t, p));
      rows.push_back(row);
    }
    return rows;
  };
  j["plain"] = {{"accuracy", plain.Accuracy()},
                {"accuracy_all_samples", PlainAccuracyAllSamples()},
                {"balanced_accuracy", plain.MeanDiagonalAccuracy()},
                {"per_class", per_class(plain)},
                {"confusion", matrix(plain)}};
  j["memory"] = {{"accuracy", with_memory.Accuracy()},
                 {"accuracy_all_samples", MemoryAccuracyAllSamples()},
                 {"balanced_accuracy", with_memory.MeanDiagonalAccuracy()},
                 {"per_class", per_class(with_memory)},
                 {"confusion", matrix(with_memory)}};
  j["baseline_majority_accuracy"] = baseline_accuracy;
  j["largest_class_share"] = largest_class_share;
  j["recipe_wheel_only_grouped_accuracy"] = kRecipeWheelOnlyGroupedAccuracy;
  nlohmann::json bm = nlohmann::json::array();
  for (std::size_t i = 0; i < memory_values.size(); ++i)
    bm.push_back({{"a", memory_values[i]}, {"accuracy", accuracy_by_memory[i]}});
  j["accuracy_by_memory"] = bm;
  nlohmann::json folds_j = nlohmann::json::array();
  for (const auto& f : folds)
    folds_j.push_back({{"test_runs", f.test_runs},
                       {"plain", f.plain.ToJson()},
                       {"memory", f.with_memory.ToJson()},
                       {"inner_plain_accuracy", f.inner_plain_accuracy},
                       {"inner_memory_accuracy", f.inner_memory_accuracy},
                       {"test_samples", f.test_samples},
                       {"plain_accuracy", f.plain_accuracy},
                       {"memory_accuracy", f.memory_accuracy}});
  j["folds"] = folds_j;
  nlohmann::json runs_j = nlohmann::json::array();
  for (const auto& r : run_results)
    runs_j.push_back({{"run", r.name},
                      {"fold", r.fold + 1},
                      {"samples", r.samples},
                      {"standstill", r.standstill},
                      {"correct_plain", r.correct_plain},
                      {"correct_memory", r.correct_memory}});
  j["per_run"] = runs_j;
  nlohmann::json grid_j = nlohmann::json::array();
  for (const auto& g : grid) grid_j.push_back({{"config", g.config.ToJson()}, {"accuracy_by_a", g.accuracy}});
  j["grid"] = grid_j;
  j["final_plain_config"] = final_plain_config.ToJson();
  j["final_config"] = final_config.ToJson();
  nlohmann::json curves_j = nlohmann::json::array();
  for (const auto& c : curves) {
    std::vector<double> coef(c.model.coefficients.begin(),
                             c.model.coefficients.begin() + static_cast<std::ptrdiff_t>(c.model.degree + 1));
    curves_j.push_back({{"terrain", c.terrain},
                        {"coefficients_in_t", coef},
                        {"t", "2 v / range - 1"},
                        {"range", c.model.range},
                        {"v_low", c.model.v_low},
                        {"v_high", c.model.v_high},
                        {"sigma", c.sigma},
                        {"samples", c.samples},
                        {"bin_centre", c.bin_centre},
                        {"bin_mean", c.bin_mean},
                        {"bin_sd", c.bin_sd},
                        {"bin_count", c.bin_count}});
  }
  j["curves"] = curves_j;
  if (mixed.present) {
    j["mixed"] = {
        {"run", mixed.run},
        {"samples", mixed.samples},
        {"labelled_classified", mixed.labelled},
        {"standstill", mixed.standstill},
        {"plain_accuracy",
         mixed.labelled == 0 ? 0.0 : static_cast<double>(mixed.correct_plain) / static_cast<double>(mixed.labelled)},
        {"memory_accuracy",
         mixed.labelled == 0 ? 0.0 : static_cast<double>(mixed.correct_memory) / static_cast<double>(mixed.labelled)}};
  }
  j["options"] = {{"nominal_current", options.nominal_current},
                  {"energy_windows", options.energy_windows},
                  {"standstill_speed", options.standstill_speed},
                  {"speed_range", options.speed_range},
                  {"residual_bin_width", options.residual_bin_width},
                  {"clamp_to_fitted_speeds", options.clamp_to_fitted_speeds},
                  {"clamp_quantile", options.clamp_quantile},
                  {"residual_min_bin_samples", options.residual_min_bin_samples}};
  j["seconds"] = seconds;
  return j;
}

namespace {

std::string Pct(double v) { return fmt::format("{:.2f} %", 100.0 * v); }

std::string ConfusionText(const eval::ConfusionMatrix& m, const std::vector<std::string>& classes) {
  std::string s = fmt::format("{:>12}", "true \\ pred");
  for (const auto& c : classes) s += fmt::format(" {:>10}", c.substr(0, 10));
  s += "\n";
  for (std::size_t t = 0; t < classes.size(); ++t) {
    s += fmt::format("{:>12}", classes[t].substr(0, 12));
    for (std::size_t p = 0; p < classes.size(); ++p) s += fmt::format(" {:>10}", m.Count(t, p));
    s += "\n";
  }
  return s;
}

}  // namespace

std::string FormatBorealEnergyTables(const BorealEnergyResult& r) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it, "Wheel-energy classifier on BorealTC ({} runs, {} samples, {} folds grouped by run)\n", r.runs,
                 r.samples, r.options.folds);
  fmt::format_to(it, "standstill (mean |w| < {} m/s), unclassified: {} samples ({:.2f} %)\n",
                 r.options.standstill_speed, r.standstill,
                 r.samples == 0 ? 0.0 : 100.0 * static_cast<double>(r.standstill) / static_cast<double>(r.samples));
  fmt::format_to(it, "{:<44} {:>10} {:>14} {:>10}\n", "", "accuracy", "all samples", "balanced");
  fmt::format_to(it, "{:<44} {:>10} {:>14} {:>10}\n", "energy classifier, no memory (a = 1)", Pct(r.plain.Accuracy()),
                 Pct(r.PlainAccuracyAllSamples()), Pct(r.plain.MeanDiagonalAccuracy()));
  fmt::format_to(it, "{:<44} {:>10} {:>14} {:>10}\n", "energy classifier, with memory (a by inner CV)",
                 Pct(r.with_memory.Accuracy()), Pct(r.MemoryAccuracyAllSamples()),
                 Pct(r.with_memory.MeanDiagonalAccuracy()));
  fmt::format_to(it, "{:<44} {:>10}\n", "majority class of the training folds", Pct(r.baseline_accuracy));
  fmt::format_to(it, "{:<44} {:>10}\n", "share of the largest class (hindsight)", Pct(r.largest_class_share));
  fmt::format_to(it, "{:<44} {:>10}\n", "recipe, wheel only, grouped (docs/borealtc.md)",
                 Pct(BorealEnergyResult::kRecipeWheelOnlyGroupedAccuracy));
  fmt::format_to(it, "\nPer class (precision / recall / F1 %, support):\n{:<12} {:>22} {:>22} {:>8}\n", "class",
                 "no memory", "with memory", "support");
  for (std::size_t c = 0; c < r.classes.size(); ++c)
    fmt::format_to(it, "{:<12} {:>6.1f} {:>6.1f} {:>6.1f}   {:>6.1f} {:>6.1f} {:>6.1f}   {:>8}\n", r.classes[c],
                   100 * r.plain.Precision(c), 100 * r.plain.Recall(c), 100 * r.plain.F1(c),
                   100 * r.with_memory.Precision(c), 100 * r.with_memory.Recall(c), 100 * r.with_memory.F1(c),
                   r.plain.Support(c));
  fmt::format_to(it, "\nConfusion, no memory:\n{}", ConfusionText(r.plain, r.classes));
  fmt::format_to(it, "Confusion, with memory:\n{}", ConfusionText(r.with_memory, r.classes));
  fmt::format_to(it, "\nAccuracy per fixed memory coefficient a (other choices by inner CV):\n");
  for (std::size_t i = 0; i < r.memory_values.size(); ++i)
    fmt::format_to(it, "  a = {:<6g} {}\n", r.memory_values[i], Pct(r.accuracy_by_memory[i]));
  fmt::format_to(it, "\nChoices per fold (inner CV on the training runs):\n");
  for (std::size_t k = 0; k < r.folds.size(); ++k)
    fmt::format_to(it, "  fold {}: {} runs, {} samples; no memory: {} -> {}; memory: {} -> {}\n", k + 1,
                   r.folds[k].test_runs.size(), r.folds[k].test_samples, r.folds[k].plain.Describe(),
                   Pct(r.folds[k].plain_accuracy), r.folds[k].with_memory.Describe(), Pct(r.folds[k].memory_accuracy));
  if (!r.grid.empty()) {
    fmt::format_to(it,
                   "\nDiagnostic: outer-CV accuracy of every fixed configuration (not used for any choice)\n{:<22} "
                   "{:>6} {:>3} {:>4}",
                   "variable", "R/C_e", "N", "deg");
    for (const double a : r.memory_values) fmt::format_to(it, " {:>8}", fmt::format("a={:g}", a));
    s += "\n";
    for (const auto& g : r.grid) {
      fmt::format_to(it, "{:<22} {:>6} {:>3} {:>4}", SpeedVariableName(g.config.variable),
                     RatioText(g.config.resistance_ratio), g.config.energy_window, g.config.degree);
      for (const double a : g.accuracy) fmt::format_to(it, " {:>8.2f}", 100 * a);
      s += "\n";
    }
  }
  fmt::format_to(it, "\nFinal models (all runs): no memory {}; with memory {}\n", r.final_plain_config.Describe(),
                 r.final_config.Describe());
  for (const auto& c : r.curves) {
    fmt::format_to(it, "  {:<12} sigma {:.4f}, {} samples, f(v) in t = 2v/{:g} - 1:", c.terrain, c.sigma, c.samples,
                   c.model.range);
    for (std::size_t j = 0; j <= c.model.degree; ++j) fmt::format_to(it, " {:+.5f}", c.model.coefficients[j]);
    s += "\n";
  }
  if (r.mixed.present) {
    const double n = static_cast<double>(std::max<std::size_t>(r.mixed.labelled, 1));
    fmt::format_to(
        it, "\nMIXED run {} (final models; {} labelled moving samples, {} standstill): no memory {}, with memory {}\n",
        r.mixed.run, r.mixed.labelled, r.mixed.standstill, Pct(static_cast<double>(r.mixed.correct_plain) / n),
        Pct(static_cast<double>(r.mixed.correct_memory) / n));
  }
  fmt::format_to(it, "({:.1f} s)\n", r.seconds);
  return s;
}

std::string RenderBorealEnergySection(const BorealEnergyResult& r) {
  using eval::HtmlEscape;
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it, "<section id=\"wheel-energy-borealtc\">\n<h2>Wheel-energy classifier on BorealTC (grouped by run)</h2>\n");
  fmt::format_to(it,
                 "<p class=\"kpi\">No memory <b>{}</b> &middot; with memory <b>{}</b> &middot; majority class of the "
                 "training folds {} (largest class {}) &middot; recipe (wheel only, grouped) {}</p>\n",
                 Pct(r.plain.Accuracy()), Pct(r.with_memory.Accuracy()), Pct(r.baseline_accuracy),
                 Pct(r.largest_class_share), Pct(BorealEnergyResult::kRecipeWheelOnlyGroupedAccuracy));
  fmt::format_to(
      it,
      "<p>{} runs, {} samples, {} folds grouped by run; {} standstill samples (mean |w| &lt; {} m/s) unclassified. "
      "Final models: {}.</p>\n",
      r.runs, r.samples, r.options.folds, r.standstill, r.options.standstill_speed,
      HtmlEscape(r.final_config.Describe()));
  std::vector<eval::LineSeries> data, fits;
  double y_max = 0.0;
  for (const auto& c : r.curves) {
    eval::LineSeries d{c.terrain + " (binned mean +- sd)", c.bin_centre, c.bin_mean, c.bin_sd};
    data.push_back(d);
    for (std::size_t i = 0; i < c.bin_mean.size(); ++i) {
      y_max = std::max(y_max, c.bin_mean[i] + c.bin_sd[i]);
    }
  }
  for (const auto& c : r.curves) {
    eval::LineSeries f{c.terrain + " f(v)", {}, {}, {}};
    double hi = 0.0;
    for (const double b : c.bin_centre) hi = std::max(hi, b + 0.5 * r.options.residual_bin_width);
    for (int i = 0; i <= 40; ++i) {
      const double v = hi * i / 40.0;
      f.x.push_back(v);
      f.y.push_back(c.model.Evaluate(v));
    }
    fits.push_back(f);
  }
  const std::string x_label = fmt::format("model variable v = {} (m/s)", SpeedVariableName(r.final_config.variable));
  s += "<div class=\"grid\">\n";
  s += eval::LineChart("K_e over speed per terrain: data", x_label, "K_e (units of I_n)", data, 0.0, y_max * 1.05);
  s += eval::LineChart("K_e over speed per terrain: fitted polynomials f_s(v)", x_label, "K_e (units of I_n)", fits,
                       0.0, y_max * 1.05);
  s += eval::ConfusionHeatmap(r.plain, r.classes, "Confusion, no memory", Pct(r.plain.Accuracy()), "samples");
  s += eval::ConfusionHeatmap(r.with_memory, r.classes, "Confusion, with memory", Pct(r.with_memory.Accuracy()),
                              "samples");
  s += "</div>\n";
  s += "<table><tr><th class=\"n\">class</th><th>precision</th><th>recall</th><th>F1</th><th>precision (memory)</th>"
       "<th>recall (memory)</th><th>F1 (memory)</th><th>support</th></tr>\n";
  for (std::size_t c = 0; c < r.classes.size(); ++c)
    fmt::format_to(
        it,
        "<tr><td class=\"n\">{}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.1f}</td>"
        "<td>{:.1f}</td><td>{}</td></tr>\n",
        HtmlEscape(r.classes[c]), 100 * r.plain.Precision(c), 100 * r.plain.Recall(c), 100 * r.plain.F1(c),
        100 * r.with_memory.Precision(c), 100 * r.with_memory.Recall(c), 100 * r.with_memory.F1(c), r.plain.Support(c));
  s += "</table>\n<h3>Accuracy per memory coefficient a</h3>\n<table><tr><th>a</th><th>accuracy</th></tr>\n";
  for (std::size_t i = 0; i < r.memory_values.size(); ++i)
    fmt::format_to(it, "<tr><td>{:g}</td><td>{}</td></tr>\n", r.memory_values[i], Pct(r.accuracy_by_memory[i]));
  s += "</table>\n";
  if (r.mixed.present) {
    const double n = static_cast<double>(std::max<std::size_t>(r.mixed.labelled, 1));
    fmt::format_to(it, "<p>MIXED run {}: {} labelled moving samples; no memory {}, with memory {}.</p>\n",
                   HtmlEscape(r.mixed.run), r.mixed.labelled, Pct(static_cast<double>(r.mixed.correct_plain) / n),
                   Pct(static_cast<double>(r.mixed.correct_memory) / n));
  }
  s += "</section>\n";
  return s;
}

void WriteBorealEnergyHtml(const BorealEnergyResult& r, const fs::path& path) {
  std::string page = eval::ReportHead("Underfoot: wheel-energy classifier on BorealTC");
  page += RenderBorealEnergySection(r);
  page += "</body></html>\n";
  eval::WriteTextFile(path, page);
}

}  // namespace underfoot::pipelines
