#include "underfoot/pipelines/skin_vibration.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/random.hpp"
#include "underfoot/eval/parallel.hpp"
#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/features/window_descriptors.hpp"
#include "underfoot/models/train/svm_train.hpp"
#include "underfoot/pipelines/block_config.hpp"
#include "underfoot/pipelines/skin_vibration_common.hpp"

namespace underfoot::pipelines {

namespace skin {

const features::SkinDescriptorSet& FindSet(const std::string& name) {
  for (const auto& s : features::kSkinDescriptorSets) {
    if (s.name == name) return s;
  }
  std::string names;
  for (const auto& s : features::kSkinDescriptorSets) names += (names.empty() ? "" : ", ") + std::string(s.name);
  throw std::invalid_argument(fmt::format("unknown skin descriptor set '{}' (one of: {})", name, names));
}

std::vector<double> SelectRows(const std::vector<std::vector<double>>& full, std::span<const std::size_t> rows,
                               std::size_t arms, std::uint8_t parts) {
  const std::size_t dim = features::SkinSelectionLength(parts, arms);
  std::vector<double> out(rows.size() * dim);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    auto r = features::SelectSkinDescriptors<double>(full[rows[k]], arms, parts,
                                                     std::span<double>(out).subspan(k * dim, dim));
    if (!r) throw std::logic_error(fmt::format("SelectSkinDescriptors: {}", r.error().message));
  }
  return out;
}

std::vector<double> Gather(const std::vector<std::vector<double>>& rows_in, std::span<const std::size_t> rows) {
  const std::size_t dim = rows_in.empty() ? 0 : rows_in[0].size();
  std::vector<double> out;
  out.reserve(rows.size() * dim);
  for (const std::size_t r : rows) out.insert(out.end(), rows_in[r].begin(), rows_in[r].end());
  return out;
}

std::vector<std::int32_t> GatherLabels(std::span<const std::int32_t> y, std::span<const std::size_t> rows) {
  std::vector<std::int32_t> out;
  out.reserve(rows.size());
  for (const std::size_t r : rows) out.push_back(y[r]);
  return out;
}

Split StratifiedSplit(std::span<const std::int32_t> y, double train_fraction, std::uint64_t seed) {
  if (!(train_fraction > 0.0 && train_fraction < 1.0)) {
    throw std::invalid_argument(fmt::format("train fraction {} must be in (0, 1)", train_fraction));
  }
  std::map<std::int32_t, std::vector<std::size_t>> by_class;
  for (std::size_t i = 0; i < y.size(); ++i) by_class[y[i]].push_back(i);
  core::SplitMix64 rng(seed);
  Split s;
  for (auto& [c, members] : by_class) {
    for (std::size_t i = members.size(); i > 1; --i) std::swap(members[i - 1], members[rng.UniformIndex(i)]);
    const auto n_train = static_cast<std::size_t>(std::lround(train_fraction * static_cast<double>(members.size())));
    for (std::size_t k = 0; k < members.size(); ++k) (k < n_train ? s.train : s.test).push_back(members[k]);
  }
  std::sort(s.train.begin(), s.train.end());
  std::sort(s.test.begin(), s.test.end());
  return s;
}

SvmOutcome SearchFitPredict(std::span<const double> x_train, std::span<const std::int32_t> y_train,
                            std::span<const double> x_test, std::size_t dim, std::size_t num_classes,
                            const eval::SvmGrid& grid, const std::vector<std::vector<std::size_t>>& assignments,
                            std::uint64_t seed, std::size_t threads) {
  const std::size_t rows = y_train.size();
  SvmOutcome out;
  const auto search = eval::SvmGridSearch(x_train, rows, dim, y_train, num_classes, grid, assignments, {}, threads);
  out.C = search.Best().C;
  out.gamma = search.Best().gamma;
  out.cv_accuracy = 100.0 * search.Best().mean_accuracy;
  out.grid = search.cells;
  models::train::SvmParams p;
  p.C = out.C;
  p.gamma = out.gamma;
  p.probability = true;
  p.seed = seed;
  const models::train::SvmPredictor predictor(models::train::TrainSvm(x_train, rows, dim, y_train, num_classes, p));
  const std::size_t n_test = dim == 0 ? 0 : x_test.size() / dim;
  std::vector<double> proba(num_classes);
  for (std::size_t i = 0; i < n_test; ++i) {
    const auto x = x_test.subspan(i * dim, dim);
    const std::int32_t label = predictor.PredictProba(x, proba);
    out.predicted.push_back(label);
    out.confidence.push_back(proba[static_cast<std::size_t>(label)]);
    out.vote_disagreements += predictor.Vote(x) != label ? 1 : 0;
  }
  return out;
}

double ClassToClusterAccuracy(std::span<const std::int32_t> truth, std::span<const std::int32_t> cluster,
                              std::size_t num_classes, std::size_t num_clusters, std::vector<std::int32_t>* majority) {
  std::vector<std::size_t> counts(num_clusters * num_classes, 0);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ++counts[static_cast<std::size_t>(cluster[i]) * num_classes + static_cast<std::size_t>(truth[i])];
  }
  std::size_t correct = 0;
  if (majority != nullptr) majority->assign(num_clusters, -1);
  for (std::size_t k = 0; k < num_clusters; ++k) {
    std::size_t best = 0, best_c = 0;
    for (std::size_t c = 0; c < num_classes; ++c) {
      if (counts[k * num_classes + c] > best) best = counts[k * num_classes + c], best_c = c;
    }
    correct += best;
    if (majority != nullptr && best > 0) (*majority)[k] = static_cast<std::int32_t>(best_c);
  }
  return truth.empty() ? 0.0 : 100.0 * static_cast<double>(correct) / static_cast<double>(truth.size());
}

Standardiser Standardiser::Fit(std::span<const double> x, std::size_t rows, std::size_t dim) {
  Standardiser s;
  s.mean.assign(dim, 0.0);
  s.scale.assign(dim, 1.0);
  for (std::size_t j = 0; j < dim; ++j) {
    core::CompensatedSum sum;
    for (std::size_t i = 0; i < rows; ++i) sum.Add(x[i * dim + j]);
    s.mean[j] = sum.Value() / static_cast<double>(rows);
    core::CompensatedSum sq;
    for (std::size_t i = 0; i < rows; ++i) sq.Add((x[i * dim + j] - s.mean[j]) * (x[i * dim + j] - s.mean[j]));
    const double sd = std::sqrt(sq.Value() / static_cast<double>(rows));
    s.scale[j] = sd > 1e-12 * std::max(1.0, std::abs(s.mean[j])) ? sd : 1.0;
  }
  return s;
}

std::vector<double> Standardiser::Apply(std::span<const double> x) const {
  std::vector<double> out(x.begin(), x.end());
  const std::size_t dim = mean.size();
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = (out[i] - mean[i % dim]) / scale[i % dim];
  return out;
}

MixtureOutcome ClusterRecords(std::span<const double> x, std::size_t rows, std::size_t dim,
                              std::span<const std::int32_t> truth, std::size_t num_classes,
                              const models::train::GaussianMixtureParams& params) {
  MixtureOutcome out;
  out.scaler = Standardiser::Fit(x, rows, dim);
  const auto z = out.scaler.Apply(x);
  out.model = models::train::FitGaussianMixture(z, rows, dim, params);
  std::vector<std::int32_t> cluster(rows);
  for (std::size_t i = 0; i < rows; ++i)
    cluster[i] = out.model.Predict(std::span<const double>(z).subspan(i * dim, dim));
  out.accuracy = ClassToClusterAccuracy(truth, cluster, num_classes, params.n_components, &out.majority);
  out.log_likelihood = out.model.Score(z, rows);
  return out;
}

MeanSd MeanAndSd(std::span<const double> v) {
  MeanSd r;
  if (v.empty()) return r;
  core::CompensatedSum s;
  for (const double x : v) s.Add(x);
  r.mean = s.Value() / static_cast<double>(v.size());
  core::CompensatedSum q;
  for (const double x : v) q.Add((x - r.mean) * (x - r.mean));
  r.sd = std::sqrt(q.Value() / static_cast<double>(v.size()));
  return r;
}

}  // namespace skin

namespace {

using skin::FindSet;

constexpr std::size_t kArms = sim::kSkinArms;

// Kaboli 2015, section V-A (texture accuracy per descriptor) and V-C (pairwise clustering of
// compliance); -1 where the paper gives no figure.
double PublishedTexture(std::string_view set) {
  if (set == "activity") return 30.0;
  if (set == "mobility") return 86.0;
  if (set == "complexity") return 91.0;
  if (set == "mobility+correlation" || set == "mobility+complexity") return 100.0;
  return -1.0;
}

double PublishedPair(std::string_view a, std::string_view b) {
  const auto is = [&](std::string_view x, std::string_view y) { return (a == x && b == y) || (a == y && b == x); };
  if (is("glass", "sponge")) return 100.0;
  if (is("sand_paper", "bubble_plastic")) return 56.0;
  return -1.0;
}

void Report(const SkinVibrationOptions& o, const std::string& step, std::size_t done, std::size_t total) {
  if (o.progress) o.progress(step, done, total);
}

}  // namespace

const std::vector<std::string>& SkinForceFeatureNames() {
  static const std::vector<std::string> names = {
      "mean", "std", "max", "rise_time", "hjorth_mobility", "hjorth_complexity"};
  return names;
}

/// Descriptors of the total normal force F(t) = sum over cells and sensors (Kaboli 2015, section
/// IV-B: compliance from the total normal force of the non-sliding grip): its mean, standard
/// deviation and maximum, the rise time (first sample at 90 % of the maximum, in s: a compliant
/// object is squeezed for longer before it holds), and its Hjorth mobility and complexity.
std::vector<double> SkinForceFeatures(const sim::SkinRecording& r) {
  const std::size_t n = r.samples;
  if (n < 3) throw std::invalid_argument(fmt::format("grip record of {} samples: at least 3 needed", n));
  std::vector<double> total(n, 0.0);
  for (int cell = 0; cell < sim::kSkinCells; ++cell) {
    for (int s = 0; s < sim::kSkinForceSensorsPerCell; ++s) {
      const auto ch = r.Force(cell, s);
      for (std::size_t t = 0; t < n; ++t) {
        if (!std::isfinite(ch[t])) {
          throw std::invalid_argument(
              fmt::format("grip record: force cell {} sensor {} sample {} is not finite", cell, s, t));
        }
        total[t] += ch[t];
      }
    }
  }
  using features::WindowStat;
  constexpr std::array<WindowStat, 5> kStats = {WindowStat::kMean, WindowStat::kStd, WindowStat::kMax,
                                                WindowStat::kHjorthMobility, WindowStat::kHjorthComplexity};
  std::array<double, 5> v{};
  auto ok = features::ComputeWindowStats<double>(total, kStats, v);
  if (!ok) throw std::invalid_argument(fmt::format("grip record: {}", ok.error().message));
  std::size_t rise = 0;
  while (rise < n && total[rise] < 0.9 * v[2]) ++rise;
  return {v[0], v[1], v[2], static_cast<double>(rise) / r.rate_hz, v[3], v[4]};
}

std::vector<double> SkinAccelDescriptors(const sim::SkinRecording& r) {
  std::vector<double> out(features::SkinDescriptorLength(kArms));
  const features::SkinLayout layout{kArms, sim::kSkinCellsPerArm};
  auto ok = features::ComputeSkinDescriptors<double>(std::span<const double>(r.accel), r.samples, layout, out);
  if (!ok)
    throw std::invalid_argument(
        fmt::format("skin record (texture {}, trial {}): {}", r.texture, r.trial, ok.error().message));
  return out;
}

SkinDataset BuildSkinDataset(const SkinVibrationOptions& o) {
  if (o.trials < 5)
    throw std::invalid_argument(fmt::format("trials = {}: the splits need at least 5 per object", o.trials));
  const sim::SkinSlideSimulator simulator(o.sim);
  const std::size_t objects = sim::kSkinTextures.size() * sim::kSkinWeightsKg.size();
  const std::size_t per_behaviour = objects * static_cast<std::size_t>(o.trials);
  SkinDataset d;
  d.sliding.resize(per_behaviour);
  d.grip.resize(per_behaviour);
  d.sliding_texture.resize(per_behaviour);
  d.sliding_weight.resize(per_behaviour);
  d.grip_texture.resize(per_behaviour);
  d.grip_weight.resize(per_behaviour);
  eval::ParallelFor(
      2 * per_behaviour, o.threads,
      [&](std::size_t job) {
        const bool grip = job >= per_behaviour;
        const std::size_t i = job % per_behaviour;
        const int trial = static_cast<int>(i % static_cast<std::size_t>(o.trials));
        const std::size_t object = i / static_cast<std::size_t>(o.trials);
        const int texture = static_cast<int>(object / sim::kSkinWeightsKg.size());
        const int weight = static_cast<int>(object % sim::kSkinWeightsKg.size());
        const auto rec = simulator.Run(texture, sim::kSkinWeightsKg[static_cast<std::size_t>(weight)], trial,
                                       grip ? sim::SkinBehaviour::kGrip : sim::SkinBehaviour::kSliding);
        if (grip) {
          d.grip[i] = SkinForceFeatures(rec);
          d.grip_texture[i] = texture;
          d.grip_weight[i] = weight;
        } else {
          d.sliding[i] = SkinAccelDescriptors(rec);
          d.sliding_texture[i] = texture;
          d.sliding_weight[i] = weight;
        }
      },
      [&](std::size_t done, std::size_t total) { Report(o, "simulating records", done, total); });
  return d;
}

SkinVibrationResults RunSkinVibrationStudies(const SkinVibrationOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.split_repeats < 1) throw std::invalid_argument("split_repeats must be >= 1");
  if (o.hardness_repeats < 1 || o.hardness_folds < 2 || o.hardness_inner_folds < 2) {
    throw std::invalid_argument("hardness_folds and hardness_inner_folds must be >= 2, hardness_repeats >= 1");
  }
  SkinVibrationResults res;
  res.options = o;
  res.options.progress = nullptr;
  for (const auto t : sim::kSkinTextures) res.textures.emplace_back(t);
  const std::size_t num_textures = res.textures.size();
  const SkinDataset d = BuildSkinDataset(o);
  const auto& weight_set = FindSet(o.weight_descriptor);

  // ---- Texture: one search per (descriptor set, split repeat).
  if (RunsStudy(o.studies, "texture")) {
    const std::size_t total = features::kSkinDescriptorSets.size() * o.split_repeats;
    std::size_t done = 0;
    for (const auto& set : features::kSkinDescriptorSets) {
      SkinTextureRow row;
      row.descriptor = std::string(set.name);
      row.dim = features::SkinSelectionLength(set.parts, kArms);
      row.published = PublishedTexture(set.name);
      row.confusion = eval::ConfusionMatrix(num_textures);
      std::vector<double> acc, cv;
      core::CompensatedSum confidence;
      std::size_t scored = 0;
      for (std::size_t rep = 0; rep < o.split_repeats; ++rep) {
        const std::uint64_t seed = o.seed * 1000003ULL + rep;
        const auto split = skin::StratifiedSplit(d.sliding_texture, o.texture_train_fraction, seed);
        const auto y_train = skin::GatherLabels(d.sliding_texture, split.train);
        const auto x_train = skin::SelectRows(d.sliding, split.train, kArms, set.parts);
        const auto x_test = skin::SelectRows(d.sliding, split.test, kArms, set.parts);
        const auto folds = eval::RepeatedStratifiedFolds(y_train, o.cv_folds, o.cv_repeats, seed ^ 0xC0FFEEULL);
        const auto r =
            skin::SearchFitPredict(x_train, y_train, x_test, row.dim, num_textures, o.grid, folds, seed, o.threads);
        std::size_t correct = 0;
        for (std::size_t k = 0; k < split.test.size(); ++k) {
          const std::int32_t truth = d.sliding_texture[split.test[k]];
          row.confusion.Add(truth, r.predicted[k]);
          correct += r.predicted[k] == truth ? 1 : 0;
          confidence.Add(r.confidence[k]);
        }
        scored += split.test.size();
        row.vote_disagreements += r.vote_disagreements;
        acc.push_back(100.0 * static_cast<double>(correct) / static_cast<double>(split.test.size()));
        cv.push_back(r.cv_accuracy);
        row.chosen_C.push_back(r.C);
        row.chosen_gamma.push_back(r.gamma);
        if (rep == 0 && set.name == weight_set.name) res.texture_grid = r.grid;
        Report(o, "texture: SVM grid searches", ++done, total);
      }
      const auto a = skin::MeanAndSd(acc);
      row.accuracy_mean = a.mean;
      row.accuracy_sd = a.sd;
      row.cv_accuracy_mean = skin::MeanAndSd(cv).mean;
      row.mean_confidence = scored == 0 ? 0.0 : confidence.Value() / static_cast<double>(scored);
      res.texture.push_back(std::move(row));
    }
  }

  // ---- Weight: per texture and descriptor set, a binary SVM on that texture's records.
  if (RunsStudy(o.studies, "weight")) {
    std::vector<std::vector<std::size_t>> of_texture(num_textures);
    for (std::size_t i = 0; i < d.sliding.size(); ++i)
      of_texture[static_cast<std::size_t>(d.sliding_texture[i])].push_back(i);
    const std::size_t total = features::kSkinDescriptorSets.size() * num_textures;
    std::size_t done = 0;
    for (const auto& set : features::kSkinDescriptorSets) {
      SkinWeightRow row;
      row.descriptor = std::string(set.name);
      const std::size_t dim = features::SkinSelectionLength(set.parts, kArms);
      for (std::size_t t = 0; t < num_textures; ++t) {
        const auto& members = of_texture[t];
        const auto y_all = skin::GatherLabels(d.sliding_weight, members);
        std::vector<double> acc;
        for (std::size_t rep = 0; rep < o.split_repeats; ++rep) {
          const std::uint64_t seed = o.seed * 7919ULL + rep * 131ULL + t;
          const auto split = skin::StratifiedSplit(y_all, o.weight_train_fraction, seed);
          std::vector<std::size_t> train, test;
          for (const auto k : split.train) train.push_back(members[k]);
          for (const auto k : split.test) test.push_back(members[k]);
          const auto y_train = skin::GatherLabels(d.sliding_weight, train);
          const auto x_train = skin::SelectRows(d.sliding, train, kArms, set.parts);
          const auto x_test = skin::SelectRows(d.sliding, test, kArms, set.parts);
          const std::size_t folds_n = std::min<std::size_t>(o.cv_folds, y_train.size() / 2);
          const auto folds = eval::RepeatedStratifiedFolds(y_train, folds_n, o.cv_repeats, seed ^ 0xBEEFULL);
          const auto r = skin::SearchFitPredict(x_train, y_train, x_test, dim, 2, o.grid, folds, seed, o.threads);
          std::size_t correct = 0;
          for (std::size_t k = 0; k < test.size(); ++k) correct += r.predicted[k] == d.sliding_weight[test[k]] ? 1 : 0;
          acc.push_back(100.0 * static_cast<double>(correct) / static_cast<double>(test.size()));
        }
        row.accuracy.push_back(skin::MeanAndSd(acc).mean);
        Report(o, "weight: binary SVM per texture", ++done, total);
      }
      row.mean = skin::MeanAndSd(row.accuracy).mean;
      res.weight.push_back(std::move(row));
    }
  }

  // ---- Weight categories: EM on the unlabelled records of each texture (and pooled); records of
  // unseen weights assigned to the most probable component.
  if (RunsStudy(o.studies, "categories")) {
    const sim::SkinSlideSimulator simulator(o.sim);
    // unseen[t][w] = descriptor vectors of texture t at unseen weight w (trials 1000.., fresh sessions).
    std::vector<std::vector<std::vector<std::vector<double>>>> unseen(
        num_textures, std::vector<std::vector<std::vector<double>>>(o.unseen_weights_kg.size()));
    const std::size_t jobs = num_textures * o.unseen_weights_kg.size() * static_cast<std::size_t>(o.trials);
    std::vector<std::vector<double>> flat(jobs);
    eval::ParallelFor(
        jobs, o.threads,
        [&](std::size_t job) {
          const std::size_t trial = job % static_cast<std::size_t>(o.trials);
          const std::size_t w = (job / static_cast<std::size_t>(o.trials)) % o.unseen_weights_kg.size();
          const std::size_t t = job / (static_cast<std::size_t>(o.trials) * o.unseen_weights_kg.size());
          flat[job] = SkinAccelDescriptors(simulator.Run(static_cast<int>(t), o.unseen_weights_kg[w],
                                                         1000 + static_cast<int>(trial), sim::SkinBehaviour::kSliding));
        },
        [&](std::size_t done, std::size_t total) { Report(o, "simulating unseen weights", done, total); });
    for (std::size_t job = 0; job < jobs; ++job) {
      const std::size_t w = (job / static_cast<std::size_t>(o.trials)) % o.unseen_weights_kg.size();
      const std::size_t t = job / (static_cast<std::size_t>(o.trials) * o.unseen_weights_kg.size());
      unseen[t][w].push_back(std::move(flat[job]));
    }
    const std::size_t dim = features::SkinSelectionLength(weight_set.parts, kArms);
    // The method's diagonal model first; the full covariance beside it (12 x 12 per component from
    // about 15 records each: it fits the records' accidental directions, docs/skin_vibration.md).
    for (const auto cov : {models::train::CovarianceType::kDiagonal, models::train::CovarianceType::kFull}) {
      auto params = o.mixture;
      params.n_components = 2;
      params.covariance = cov;
      params.seed = o.seed;
      for (std::size_t t = 0; t <= num_textures; ++t) {
        std::vector<std::size_t> members;
        for (std::size_t i = 0; i < d.sliding.size(); ++i) {
          if (t == num_textures || static_cast<std::size_t>(d.sliding_texture[i]) == t) members.push_back(i);
        }
        const auto x = skin::SelectRows(d.sliding, members, kArms, weight_set.parts);
        const auto truth = skin::GatherLabels(d.sliding_weight, members);
        const auto m = skin::ClusterRecords(x, members.size(), dim, truth, 2, params);
        SkinCategoryRow row;
        row.texture = t == num_textures ? "all textures" : res.textures[t];
        row.covariance = cov == models::train::CovarianceType::kFull ? "full" : "diagonal";
        row.accuracy = m.accuracy;
        row.log_likelihood = m.log_likelihood;
        for (std::size_t w = 0; w < o.unseen_weights_kg.size(); ++w) {
          std::size_t heavy = 0, n = 0;
          for (std::size_t tt = 0; tt < num_textures; ++tt) {
            if (t != num_textures && tt != t) continue;
            for (const auto& v : unseen[tt][w]) {
              std::vector<double> sel(dim);
              auto ok = features::SelectSkinDescriptors<double>(v, kArms, weight_set.parts, sel);
              if (!ok) throw std::logic_error(ok.error().message);
              const auto z = m.scaler.Apply(sel);
              const std::int32_t k = m.model.Predict(z);
              heavy += m.majority[static_cast<std::size_t>(k)] == 1 ? 1 : 0;
              ++n;
            }
          }
          row.heavy_share.push_back(n == 0 ? 0.0 : 100.0 * static_cast<double>(heavy) / static_cast<double>(n));
        }
        res.categories.push_back(std::move(row));
      }
    }
    Report(o, "weight categories: EM", 1, 1);
  }

  // ---- Hardness: SVM on the grip's force descriptors, repeated stratified k-fold, C and gamma
  // chosen inside each training fold.
  if (RunsStudy(o.studies, "hardness")) {
    const std::size_t dim = SkinForceFeatureNames().size();
    const auto outer =
        eval::RepeatedStratifiedFolds(d.grip_texture, o.hardness_folds, o.hardness_repeats, o.seed ^ 0xFACEULL);
    res.hardness.folds = o.hardness_folds;
    res.hardness.repeats = o.hardness_repeats;
    res.hardness.confusion = eval::ConfusionMatrix(num_textures);
    std::vector<double> acc;
    const std::size_t total = outer.size() * o.hardness_folds;
    std::size_t done = 0;
    for (std::size_t rep = 0; rep < outer.size(); ++rep) {
      std::size_t correct = 0;
      for (std::size_t f = 0; f < o.hardness_folds; ++f) {
        std::vector<std::size_t> train, test;
        for (std::size_t i = 0; i < outer[rep].size(); ++i) (outer[rep][i] == f ? test : train).push_back(i);
        const auto y_train = skin::GatherLabels(d.grip_texture, train);
        const auto x_train = skin::Gather(d.grip, train);
        const auto x_test = skin::Gather(d.grip, test);
        const auto inner = eval::RepeatedStratifiedFolds(y_train, o.hardness_inner_folds, 1, o.seed + rep * 31 + f);
        const auto r = skin::SearchFitPredict(x_train, y_train, x_test, dim, num_textures, o.grid, inner,
                                              o.seed + rep * 31 + f, o.threads);
        for (std::size_t k = 0; k < test.size(); ++k) {
          res.hardness.confusion.Add(d.grip_texture[test[k]], r.predicted[k]);
          correct += r.predicted[k] == d.grip_texture[test[k]] ? 1 : 0;
        }
        Report(o, "hardness: SVM on the grip force", ++done, total);
      }
      acc.push_back(100.0 * static_cast<double>(correct) / static_cast<double>(outer[rep].size()));
    }
    const auto a = skin::MeanAndSd(acc);
    res.hardness.accuracy_mean = a.mean;
    res.hardness.accuracy_sd = a.sd;
  }

  // ---- Pairwise clustering of the grip records. The holding force scales with the weight, so
  // the two textures are clustered among objects of one weight (the figure: the mean over the
  // two weights); pooling both weights is reported beside it.
  if (RunsStudy(o.studies, "pairs")) {
    const std::size_t dim = SkinForceFeatureNames().size();
    auto params = o.mixture;
    params.n_components = 2;
    params.seed = o.seed;
    const auto cluster = [&](std::size_t a, std::size_t b, int weight) {
      std::vector<std::size_t> members;
      std::vector<std::int32_t> truth;
      for (std::size_t i = 0; i < d.grip.size(); ++i) {
        const auto t = static_cast<std::size_t>(d.grip_texture[i]);
        if ((t == a || t == b) && (weight < 0 || d.grip_weight[i] == weight))
          members.push_back(i), truth.push_back(t == a ? 0 : 1);
      }
      const auto x = skin::Gather(d.grip, members);
      return skin::ClusterRecords(x, members.size(), dim, truth, 2, params).accuracy;
    };
    for (std::size_t a = 0; a < num_textures; ++a) {
      for (std::size_t b = a + 1; b < num_textures; ++b) {
        SkinPairRow row;
        row.a = static_cast<int>(a);
        row.b = static_cast<int>(b);
        for (int w = 0; w < static_cast<int>(sim::kSkinWeightsKg.size()); ++w)
          row.per_weight.push_back(cluster(a, b, w));
        row.accuracy = skin::MeanAndSd(row.per_weight).mean;
        row.pooled_accuracy = cluster(a, b, -1);
        row.published = PublishedPair(res.textures[a], res.textures[b]);
        res.pairs.push_back(std::move(row));
      }
    }
    Report(o, "pairwise clustering: EM", 1, 1);
  }

  if (RunsStudy(o.studies, "open_set")) {
    // Never-seen texture (docs/open_set.md): each texture in turn left out of training, the unknown
    // score of every recipe model, calibrated on training records only. A sliding record (its full
    // 24 descriptors) is a window and its own run (one slide; nothing to smooth over, nothing to
    // learn a curve from). A random forest, not the tuned SVM: a grid search inside every fold of
    // every held-out texture (and of its calibration folds) would cost hundreds of searches.
    WindowSet ws;
    ws.num_features = features::SkinDescriptorLength(kArms);
    for (std::size_t r = 0; r < d.sliding.size(); ++r) {
      ws.features.insert(ws.features.end(), d.sliding[r].begin(), d.sliding[r].end());
      ws.label.push_back(d.sliding_texture[r]);
      ws.run.push_back(static_cast<std::uint32_t>(r));
      ws.partition.push_back(static_cast<std::uint32_t>(r));
      ws.partition_label.push_back(d.sliding_texture[r]);
      ws.start.push_back(0);
      ws.length.push_back(1);
    }
    Recipe recipe;
    recipe.name = "skin_vibration";
    recipe.source = "recipes/skin_vibration.toml";
    recipe.classes = res.textures;
    recipe.evaluation.seed = o.seed;
    recipe.unknown.params.smoothing_windows = 1;
    OpenSetOptions so;
    so.threads = o.threads;
    so.learn_s.clear();
    so.progress = o.progress;
    models::train::RandomForestParams forest;
    forest.num_trees = o.open_set_trees;
    forest.seed = o.seed;
    forest.threads = o.threads;
    res.open_set = RunOpenSetOnWindows(
        recipe, ws, forest,
        fmt::format("the simulated skin protocol ({} sliding records, {} textures x {} weights x {} trials)",
                    d.sliding.size(), num_textures, sim::kSkinWeightsKg.size(), o.trials),
        "sliding records (24 descriptors)", so);
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace underfoot::pipelines
