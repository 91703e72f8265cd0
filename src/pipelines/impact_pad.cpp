// The impact-pad protocol and its studies (docs/impact_pad.md).
#include "underfoot/pipelines/impact_pad.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>

#include "underfoot/eval/parallel.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::pipelines {
namespace {

constexpr std::size_t kDim = features::kImpactPadFeatureCount;
constexpr std::size_t kMaxClasses = 16;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::uint64_t Mix(std::uint64_t a, std::uint64_t b) {  // splitmix64 of a combined key
  std::uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

MeanSd Summarise(const std::vector<double>& v) {
  MeanSd m;
  if (v.empty()) return m;
  m.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double ss = 0;
  for (const double x : v) ss += (x - m.mean) * (x - m.mean);
  m.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return m;
}

struct RunOutput {
  std::vector<std::array<double, kDim>> rows;
  std::array<std::array<std::vector<std::array<double, kDim>>, features::kImpactSensorCount>, 2> corrupted;
  std::vector<ImpactPadPoint> points;
  features::ImpactPadStreamCounters counters;
  std::size_t true_contacts = 0, matched = 0;
  double simulate_s = 0, extract_s = 0, corrupt_s = 0;
};

using Split = ImpactPadSplit;

}  // namespace

ImpactPadSplit MakeImpactPadSplit(const ImpactPadDataset& d, std::size_t test_per_class, std::uint64_t seed) {
  return MakeImpactPadSplit(d, test_per_class, seed, false);
}

ImpactPadSplit MakeImpactPadSplit(const ImpactPadDataset& d, std::size_t test_per_class, std::uint64_t seed,
                                  bool whole_trials) {
  std::mt19937_64 rng(seed);
  const std::size_t C = d.classes.size();
  std::vector<std::vector<int>> groups_of(C);
  std::vector<int> group_class(d.num_groups, -1);
  for (const auto& p : d.points) group_class[static_cast<std::size_t>(p.group)] = p.terrain;
  for (std::size_t g = 0; g < d.num_groups; ++g)
    if (group_class[g] >= 0) groups_of[static_cast<std::size_t>(group_class[g])].push_back(static_cast<int>(g));
  std::vector<char> is_test(d.num_groups, 0);
  std::vector<int> test_groups;
  if (whole_trials) {
    std::vector<int> group_trial(d.num_groups, -1);
    for (const auto& p : d.points) group_trial[static_cast<std::size_t>(p.group)] = p.trial;
    for (auto& gs : groups_of) {
      std::vector<int> trials;
      for (const int g : gs) trials.push_back(group_trial[static_cast<std::size_t>(g)]);
      std::sort(trials.begin(), trials.end());
      trials.erase(std::unique(trials.begin(), trials.end()), trials.end());
      if (trials.size() < 2)
        throw std::invalid_argument("impact-pad split: a terrain has fewer than 2 trials to hold one out");
      const int held = trials[std::uniform_int_distribution<std::size_t>(0, trials.size() - 1)(rng)];
      for (const int g : gs)
        if (group_trial[static_cast<std::size_t>(g)] == held)
          is_test[static_cast<std::size_t>(g)] = 1, test_groups.push_back(g);
    }
  }
  for (auto& gs : groups_of) {
    if (whole_trials) break;
    if (gs.size() <= test_per_class)
      throw std::invalid_argument(
          fmt::format("impact-pad split: a terrain has {} groups, not more than the {} test groups asked for",
                      gs.size(), test_per_class));
    std::shuffle(gs.begin(), gs.end(), rng);
    for (std::size_t k = 0; k < test_per_class; ++k)
      is_test[static_cast<std::size_t>(gs[k])] = 1, test_groups.push_back(gs[k]);
  }
  std::shuffle(test_groups.begin(), test_groups.end(), rng);
  std::vector<std::vector<std::size_t>> rows_of(d.num_groups);
  Split s;
  for (std::size_t i = 0; i < d.rows(); ++i) {
    const auto g = static_cast<std::size_t>(d.points[i].group);
    if (is_test[g] != 0)
      rows_of[g].push_back(i);
    else
      s.train.push_back(i);
  }
  for (const int g : test_groups)
    s.test.insert(s.test.end(), rows_of[static_cast<std::size_t>(g)].begin(),
                  rows_of[static_cast<std::size_t>(g)].end());
  return s;
}

namespace {

/// Rows `idx` of X restricted to `columns` (all when empty), row-major.
std::vector<double> Gather(const std::vector<double>& X, const std::vector<std::size_t>& idx,
                           const std::vector<std::size_t>& columns) {
  const std::size_t w = columns.empty() ? kDim : columns.size();
  std::vector<double> out(idx.size() * w);
  for (std::size_t r = 0; r < idx.size(); ++r) {
    const double* row = X.data() + idx[r] * kDim;
    if (columns.empty())
      std::copy(row, row + kDim, out.data() + r * w);
    else
      for (std::size_t c = 0; c < w; ++c) out[r * w + c] = row[columns[c]];
  }
  return out;
}

std::vector<std::int32_t> Labels(const ImpactPadDataset& d, const std::vector<std::size_t>& idx) {
  std::vector<std::int32_t> y(idx.size());
  for (std::size_t r = 0; r < idx.size(); ++r) y[r] = d.y[idx[r]];
  return y;
}

/// Class probabilities of every row of Xq (rows x w) under `model`.
std::vector<double> Probabilities(const models::train::Classifier& model, const std::vector<double>& Xq, std::size_t w,
                                  std::size_t C) {
  const std::size_t n = Xq.size() / w;
  std::vector<double> p(n * C);
  for (std::size_t i = 0; i < n; ++i)
    (void)model.PredictProba(std::span<const double>(Xq.data() + i * w, w), std::span<double>(p.data() + i * C, C));
  return p;
}

std::int32_t Argmax(std::span<const double> p) {
  return static_cast<std::int32_t>(std::max_element(p.begin(), p.end()) - p.begin());
}

double Accuracy(const std::vector<double>& p, const std::vector<std::int32_t>& y, std::size_t C) {
  std::size_t ok = 0;
  for (std::size_t i = 0; i < y.size(); ++i) ok += Argmax(std::span<const double>(p.data() + i * C, C)) == y[i];
  return y.empty() ? 0.0 : 100.0 * static_cast<double>(ok) / static_cast<double>(y.size());
}

/// Accuracy of the memory function run over the rows in order (reset at the start).
double MemoryAccuracy(const std::vector<double>& p, const std::vector<std::int32_t>& y, std::size_t C,
                      const models::MemoryFunctionConfig& mc, eval::ConfusionMatrix* confusion = nullptr) {
  auto mf = models::MemoryFunction<kMaxClasses>::Make(C, mc);
  if (!mf) throw std::invalid_argument(std::string("memory function: ") + mf.error().message);
  std::array<double, kMaxClasses> s{};
  std::size_t ok = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    mf->Step(std::span<const double>(p.data() + i * C, C), std::span<double>(s.data(), C));
    const auto label = Argmax(std::span<const double>(s.data(), C));
    ok += label == y[i];
    if (confusion != nullptr) confusion->Add(y[i], label);
  }
  return y.empty() ? 0.0 : 100.0 * static_cast<double>(ok) / static_cast<double>(y.size());
}

models::train::RandomForestParams ForestParams(const ImpactPadStudyOptions& o, std::uint64_t seed) {
  models::train::RandomForestParams p;
  p.num_trees = o.trees;
  p.seed = seed;
  p.threads = 1;  // the repetitions run in parallel instead
  return p;
}

std::unique_ptr<models::train::Classifier> Fit(const models::train::ModelSpec& spec, const std::vector<double>& X,
                                               std::size_t w, const std::vector<std::int32_t>& y, std::size_t C) {
  auto m = models::train::MakeClassifier(spec);
  m->Fit(X, y.size(), w, y, C);
  return m;
}

bool Wants(const ImpactPadStudyOptions& o, const char* study) {
  return o.studies.empty() || std::find(o.studies.begin(), o.studies.end(), study) != o.studies.end();
}

}  // namespace

std::vector<std::size_t> MakeChangeSequence(const std::vector<std::vector<std::size_t>>& pool, std::size_t length,
                                            std::size_t changes, std::uint64_t seed) {
  const std::size_t C = pool.size();
  if (C < 2 || length < 1) throw std::invalid_argument("change sequence: needs at least 2 classes and a length >= 1");
  for (std::size_t c = 0; c < C; ++c)
    if (pool[c].empty()) throw std::invalid_argument(fmt::format("change sequence: class {} has no test rows", c));
  std::mt19937_64 rng(seed);
  changes = std::min(changes, length - 1);
  std::vector<std::size_t> positions(length - 1);
  std::iota(positions.begin(), positions.end(), std::size_t{1});
  std::shuffle(positions.begin(), positions.end(), rng);
  positions.resize(changes);
  std::sort(positions.begin(), positions.end());
  std::vector<std::size_t> cursor(C, 0);
  std::vector<std::size_t> seq;
  seq.reserve(length);
  std::size_t terrain = std::uniform_int_distribution<std::size_t>(0, C - 1)(rng);
  std::size_t next_change = 0;
  for (std::size_t i = 0; i < length; ++i) {
    if (next_change < positions.size() && positions[next_change] == i) {
      ++next_change;
      const std::size_t other = std::uniform_int_distribution<std::size_t>(0, C - 2)(rng);
      terrain = other >= terrain ? other + 1 : other;
    }
    const auto& rows = pool[terrain];
    seq.push_back(rows[cursor[terrain]++ % rows.size()]);
  }
  return seq;
}

ImpactPadDataset BuildImpactPadDataset(const ImpactPadDatasetOptions& o) {
  features::ValidateImpactPadFeatureConfig(o.features);
  if (o.trials < 1 || o.sets < 1) throw std::invalid_argument("impact-pad dataset: trials and sets must be >= 1");
  if (o.features.fast_rate_hz != o.sim.fast_rate_hz || o.features.slow_rate_hz != o.sim.slow_rate_hz)
    throw std::invalid_argument(
        fmt::format("impact-pad dataset: the feature config expects {} / {} Hz but the simulator runs {} / {} Hz",
                    o.features.slow_rate_hz, o.features.fast_rate_hz, o.sim.slow_rate_hz, o.sim.fast_rate_hz));
  const sim::ImpactPadSimulator simulator(o.sim);
  const std::size_t T = sim::kImpactPadTerrains.size();
  const std::size_t runs = T * static_cast<std::size_t>(o.trials) * static_cast<std::size_t>(o.sets);
  std::vector<RunOutput> out(runs);
  eval::ParallelFor(
      runs, o.threads,
      [&](std::size_t run) {
        const int set = static_cast<int>(run % static_cast<std::size_t>(o.sets));
        const int trial =
            static_cast<int>((run / static_cast<std::size_t>(o.sets)) % static_cast<std::size_t>(o.trials));
        const int terrain =
            static_cast<int>(run / (static_cast<std::size_t>(o.sets) * static_cast<std::size_t>(o.trials)));
        auto t0 = Clock::now();
        const auto rec = simulator.Run(terrain, trial, set);
        RunOutput& r = out[run];
        r.simulate_s = Seconds(t0);
        r.true_contacts = rec.contacts.size();
        t0 = Clock::now();
        int impact = 0;
        features::ExtractImpacts(
            o.features, rec.slow, rec.fast,
            [&](const features::ImpactPadImpact& imp, const features::ImpactSegmentView& seg,
                features::ImpactFeatureComputer& computer) {
              r.rows.push_back(imp.features);
              r.points.push_back({terrain, trial, set, impact, static_cast<int>(run), imp.onset_s});
              for (const auto& c : rec.contacts)
                if (std::abs(c.start_s - imp.onset_s) < 0.2) {
                  ++r.matched;
                  break;
                }
              if (o.corrupted_variants) {
                const auto tc = Clock::now();
                for (std::size_t kind = 0; kind < 2; ++kind)
                  for (std::size_t s = 0; s < features::kImpactSensorCount; ++s) {
                    auto row = imp.features;
                    computer.ComputeCorrupted(
                        seg, static_cast<features::ImpactSensor>(s),
                        kind == 0 ? features::SensorCorruption::kWhiteNoise : features::SensorCorruption::kZeros,
                        Mix(o.sim.seed, Mix(run, Mix(static_cast<std::uint64_t>(impact), s))), row);
                    r.corrupted[kind][s].push_back(row);
                  }
                r.corrupt_s += Seconds(tc);
              }
              ++impact;
            },
            &r.counters);
        r.extract_s = Seconds(t0) - r.corrupt_s;
      },
      [&](std::size_t done, std::size_t total) {
        if (o.progress) o.progress("simulate and extract the impacts", done, total);
      });

  ImpactPadDataset d;
  d.classes.assign(sim::kImpactPadTerrains.begin(), sim::kImpactPadTerrains.end());
  const auto names = features::ImpactPadFeatureNames(o.features);
  d.feature_names.assign(names.begin(), names.end());
  d.num_groups = runs;
  for (auto& r : out) {
    for (std::size_t i = 0; i < r.rows.size(); ++i) {
      d.X.insert(d.X.end(), r.rows[i].begin(), r.rows[i].end());
      d.y.push_back(r.points[i].terrain);
      d.points.push_back(r.points[i]);
      if (o.corrupted_variants)
        for (std::size_t kind = 0; kind < 2; ++kind)
          for (std::size_t s = 0; s < features::kImpactSensorCount; ++s)
            d.corrupted[kind][s].insert(d.corrupted[kind][s].end(), r.corrupted[kind][s][i].begin(),
                                        r.corrupted[kind][s][i].end());
    }
    d.counters.slow_frames += r.counters.slow_frames;
    d.counters.fast_frames += r.counters.fast_frames;
    d.counters.contacts += r.counters.contacts;
    d.counters.impacts += r.counters.impacts;
    d.counters.too_short += r.counters.too_short;
    d.counters.too_long += r.counters.too_long;
    d.counters.truncated += r.counters.truncated;
    d.true_contacts += r.true_contacts;
    d.matched_contacts += r.matched;
    d.simulate_s += r.simulate_s;
    d.extract_s += r.extract_s;
    d.corrupt_s += r.corrupt_s;
  }
  return d;
}

void WriteImpactPadFeaturesCsv(const std::filesystem::path& path, const ImpactPadDataset& d) {
  io::AtomicOutputFile file(path);  // atomic: the old file stays until the new one is complete
  std::ostream& f = file.stream();
  f << "run,terrain,trial,set,impact,group,label";
  for (const auto& n : d.feature_names) f << ',' << n;
  f << '\n';
  std::string line;
  for (std::size_t i = 0; i < d.rows(); ++i) {
    const auto& p = d.points[i];
    const std::string& terrain = d.classes[static_cast<std::size_t>(p.terrain)];
    line = fmt::format("{},{},{},{},{},{},{}", io::CsvField(fmt::format("{}_{}_{}", terrain, p.trial, p.set)),
                       p.terrain, p.trial, p.set, p.impact, p.group, io::CsvField(terrain));
    for (const double v : d.Row(i)) line += fmt::format(",{:.17g}", v);
    f << line << '\n';
  }
  file.Commit();
}

ImpactPadDataset ReadImpactPadFeaturesCsv(const std::filesystem::path& path) {
  io::InputLineReader f(path, io::kRecordingCsvLimits);  // bounded lines (docs/formats.md "Bounds")
  ImpactPadDataset d;
  d.classes.assign(sim::kImpactPadTerrains.begin(), sim::kImpactPadTerrains.end());
  d.feature_names.assign(features::ImpactPadFeatureNames().begin(), features::ImpactPadFeatureNames().end());
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::size_t b = 0;
    for (;;) {
      const std::size_t e = line.find(',', b);
      cells.push_back(line.substr(b, e == std::string::npos ? std::string::npos : e - b));
      if (e == std::string::npos) return cells;
      b = e + 1;
    }
  };
  std::string line;
  if (!f.Next(line)) throw std::invalid_argument(path.string() + ":1: empty file");
  const auto header = split(line);
  const std::vector<std::string> meta = {"run", "terrain", "trial", "set", "impact", "group", "label"};
  if (header.size() != meta.size() + kDim)
    throw std::invalid_argument(fmt::format("{}:1: {} columns, expected {} (7 + the 81 features)", path.string(),
                                            header.size(), meta.size() + kDim));
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string& want = c < meta.size() ? meta[c] : d.feature_names[c - meta.size()];
    if (header[c] != want)
      throw std::invalid_argument(
          fmt::format("{}:1:{}: column '{}', expected '{}'", path.string(), c + 1, header[c], want));
  }
  std::size_t line_no = 1;
  int max_group = -1;
  while (f.Next(line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto cells = split(line);
    if (cells.size() != header.size())
      throw std::invalid_argument(
          fmt::format("{}:{}: {} fields, expected {}", path.string(), line_no, cells.size(), header.size()));
    const auto number = [&](std::size_t c) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(cells[c], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cells[c].size() || !std::isfinite(v))
        throw std::invalid_argument(fmt::format("{}:{}:{}: {}: '{}' is not a finite number", path.string(), line_no,
                                                c + 1, header[c], cells[c]));
      return v;
    };
    ImpactPadPoint p;
    p.terrain = static_cast<int>(number(1));
    p.trial = static_cast<int>(number(2));
    p.set = static_cast<int>(number(3));
    p.impact = static_cast<int>(number(4));
    p.group = static_cast<int>(number(5));
    if (p.terrain < 0 || static_cast<std::size_t>(p.terrain) >= d.classes.size() ||
        cells[6] != d.classes[static_cast<std::size_t>(p.terrain)])
      throw std::invalid_argument(
          fmt::format("{}:{}:7: label '{}' does not match terrain {}", path.string(), line_no, cells[6], cells[1]));
    if (p.group < 0) throw std::invalid_argument(fmt::format("{}:{}:6: negative group", path.string(), line_no));
    for (std::size_t k = 0; k < kDim; ++k) d.X.push_back(number(meta.size() + k));
    d.y.push_back(p.terrain);
    d.points.push_back(p);
    max_group = std::max(max_group, p.group);
  }
  if (d.rows() == 0) throw std::invalid_argument(path.string() + ": no rows");
  d.num_groups = static_cast<std::size_t>(max_group + 1);
  return d;
}

ImpactPadResults RunImpactPadStudies(const ImpactPadDataset& d, const ImpactPadStudyOptions& o) {
  if (d.rows() == 0) throw std::invalid_argument("impact-pad studies: the dataset has no impacts");
  if (o.repetitions < 1) throw std::invalid_argument("impact-pad studies: repetitions must be >= 1");
  const auto t_all = Clock::now();
  const std::size_t C = d.classes.size();
  ImpactPadResults res;
  res.options = o;
  res.classes = d.classes;
  res.feature_names = d.feature_names;
  res.rows = d.rows();
  res.groups = d.num_groups;
  res.counters = d.counters;
  res.true_contacts = d.true_contacts;
  res.matched_contacts = d.matched_contacts;
  res.simulate_s = d.simulate_s;
  res.extract_s = d.extract_s;
  res.corrupt_s = d.corrupt_s;
  res.rf_confusion = eval::ConfusionMatrix(C);
  res.memory_confusion = eval::ConfusionMatrix(C);
  const std::size_t R = o.repetitions, RS = std::min(o.study_repetitions, o.repetitions);
  const auto progress = [&](const std::string& step, std::size_t done, std::size_t total) {
    if (o.progress) o.progress(step, done, total);
  };

  // Repetition r: split, fits, test probabilities. The forests of the first RS repetitions are kept
  // for the corruption study.
  struct Rep {
    Split split;
    std::vector<std::int32_t> y_test;
    std::vector<double> rf_p;
    std::unique_ptr<models::train::Classifier> forest;
    double knn = 0, nb = 0, svm = 0, rf = 0, rf_fit_s = 0;
    std::array<double, 3> memory{};  // exponential, linear, polynomial
    std::vector<double> importances;
    eval::ConfusionMatrix rf_conf, mem_conf;
  };
  std::vector<Rep> reps(R);
  const bool compare = Wants(o, "compare"), changes = Wants(o, "changes"), corruption = Wants(o, "corruption");
  const models::MemoryFunctionConfig linear{models::MemoryForm::kLinear, 1.0, 1.0};
  const models::MemoryFunctionConfig polynomial{models::MemoryForm::kPolynomial, 2.0, 3.0};
  if (compare || changes || corruption) {
    eval::ParallelFor(
        R, o.threads,
        [&](std::size_t r) {
          Rep& rep = reps[r];
          rep.split = MakeImpactPadSplit(d, o.test_groups_per_class, Mix(o.seed, r));
          const auto Xtr = Gather(d.X, rep.split.train, {}), Xte = Gather(d.X, rep.split.test, {});
          const auto ytr = Labels(d, rep.split.train);
          rep.y_test = Labels(d, rep.split.test);
          const auto t0 = Clock::now();
          rep.forest = Fit(ForestParams(o, Mix(o.seed + 1, r)), Xtr, kDim, ytr, C);
          rep.rf_fit_s = Seconds(t0);
          rep.rf_p = Probabilities(*rep.forest, Xte, kDim, C);
          rep.rf = Accuracy(rep.rf_p, rep.y_test, C);
          rep.importances = rep.forest->FeatureImportances();
          rep.rf_conf = eval::ConfusionMatrix(C);
          rep.mem_conf = eval::ConfusionMatrix(C);
          for (std::size_t i = 0; i < rep.y_test.size(); ++i)
            rep.rf_conf.Add(rep.y_test[i], Argmax(std::span<const double>(rep.rf_p.data() + i * C, C)));
          rep.memory[0] = MemoryAccuracy(rep.rf_p, rep.y_test, C, o.memory, &rep.mem_conf);
          rep.memory[1] = MemoryAccuracy(rep.rf_p, rep.y_test, C, linear);
          rep.memory[2] = MemoryAccuracy(rep.rf_p, rep.y_test, C, polynomial);
          if (compare) {
            rep.knn =
                Accuracy(Probabilities(*Fit(models::train::KnnParams{.k = 1, .standardize = true}, Xtr, kDim, ytr, C),
                                       Xte, kDim, C),
                         rep.y_test, C);
            rep.nb = Accuracy(Probabilities(*Fit(models::train::GaussianNbParams{}, Xtr, kDim, ytr, C), Xte, kDim, C),
                              rep.y_test, C);
            models::train::SvmParams sp;
            sp.C = o.svm_c;
            sp.gamma = o.svm_gamma;
            sp.probability = false;
            sp.seed = Mix(o.seed + 2, r);
            rep.svm = Accuracy(Probabilities(*Fit(sp, Xtr, kDim, ytr, C), Xte, kDim, C), rep.y_test, C);
          }
          if (r >= RS) rep.forest.reset();
        },
        [&](std::size_t done, std::size_t total) { progress(compare ? "model comparison" : "forests", done, total); });

    std::vector<double> knn, nb, svm, rf, mexp, mlin, mpoly, fit_s;
    res.importances.assign(kDim, 0.0);
    for (const auto& rep : reps) {
      knn.push_back(rep.knn), nb.push_back(rep.nb), svm.push_back(rep.svm), rf.push_back(rep.rf);
      mexp.push_back(rep.memory[0]), mlin.push_back(rep.memory[1]), mpoly.push_back(rep.memory[2]);
      fit_s.push_back(rep.rf_fit_s);
      for (std::size_t k = 0; k < kDim && k < rep.importances.size(); ++k)
        res.importances[k] += rep.importances[k] / static_cast<double>(R);
      for (std::size_t a = 0; a < C; ++a)
        for (std::size_t b = 0; b < C; ++b)
          for (std::size_t n = 0; n < rep.rf_conf.Count(a, b); ++n)
            res.rf_confusion.Add(static_cast<std::int32_t>(a), static_cast<std::int32_t>(b));
      for (std::size_t a = 0; a < C; ++a)
        for (std::size_t b = 0; b < C; ++b)
          for (std::size_t n = 0; n < rep.mem_conf.Count(a, b); ++n)
            res.memory_confusion.Add(static_cast<std::int32_t>(a), static_cast<std::int32_t>(b));
    }
    res.rf_fit_s = Summarise(fit_s).mean;
    if (compare) {
      res.comparison = {{"kNN (k = 1)", Summarise(knn), 85.7},
                        {"Gaussian naive Bayes", Summarise(nb), 78.8},
                        {"RBF SVM (libsvm)", Summarise(svm), 87.5},
                        {"random forest", Summarise(rf), 96.2},
                        {"random forest + memory (exponential)", Summarise(mexp), 96.5},
                        {"random forest + memory (linear)", Summarise(mlin), 0},
                        {"random forest + memory (polynomial)", Summarise(mpoly), 0}};
      res.studies_run.push_back("compare");
    }
  }

  if (changes) {
    for (std::size_t k = 0; k < o.changes_per_1000.size(); ++k) {
      const int n = o.changes_per_1000[k];
      if (n < 0 || n > 999) throw std::invalid_argument(fmt::format("changes_per_1000: {} is outside 0..999", n));
      std::vector<double> a_rf, a_mem;
      for (std::size_t r = 0; r < R; ++r) {
        const Rep& rep = reps[r];
        std::vector<std::vector<std::size_t>> pool(C);  // positions in the test set, per terrain, in order
        for (std::size_t i = 0; i < rep.y_test.size(); ++i) pool[static_cast<std::size_t>(rep.y_test[i])].push_back(i);
        const auto seq = MakeChangeSequence(pool, 1000, static_cast<std::size_t>(n),
                                            Mix(o.seed + 3, Mix(r, static_cast<std::uint64_t>(n))));
        std::vector<double> p(seq.size() * C);
        std::vector<std::int32_t> y(seq.size());
        for (std::size_t i = 0; i < seq.size(); ++i) {
          std::copy_n(rep.rf_p.data() + seq[i] * C, C, p.data() + i * C);
          y[i] = rep.y_test[seq[i]];
        }
        a_rf.push_back(Accuracy(p, y, C));
        a_mem.push_back(MemoryAccuracy(p, y, C, o.memory));
      }
      res.changes.push_back({n, Summarise(a_rf), Summarise(a_mem)});
      progress("terrain-change study", k + 1, o.changes_per_1000.size());
    }
    for (std::size_t k = 0; k < res.changes.size(); ++k) {
      const double gain = res.changes[k].memory.mean - res.changes[k].rf.mean;
      if (gain <= 0) {
        if (k == 0) {
          res.crossover = res.changes[0].changes;
        } else {
          const double g0 = res.changes[k - 1].memory.mean - res.changes[k - 1].rf.mean;
          const double x0 = res.changes[k - 1].changes, x1 = res.changes[k].changes;
          res.crossover = x0 + (x1 - x0) * g0 / (g0 - gain);
        }
        break;
      }
    }
    res.studies_run.push_back("changes");
  }

  if (corruption) {
    if (d.corrupted[0][0].empty())
      throw std::invalid_argument("impact-pad corruption study: the dataset was built without corrupted variants");
    const std::size_t ratios = o.corruption_ratios.size();
    std::array<std::vector<std::vector<double>>, 3> a_rf, a_mem;
    for (auto& v : a_rf) v.assign(ratios, {});
    for (auto& v : a_mem) v.assign(ratios, {});
    std::mutex mu;
    eval::ParallelFor(
        RS, o.threads,
        [&](std::size_t r) {
          const Rep& rep = reps[r];
          const std::size_t n = rep.split.test.size();
          for (std::size_t kind = 0; kind < 3; ++kind)
            for (std::size_t k = 0; k < ratios; ++k) {
              const double ratio = o.corruption_ratios[k];
              if (!(ratio >= 0 && ratio <= 1))
                throw std::invalid_argument(fmt::format("corruption ratio {} is outside [0, 1]", ratio));
              std::mt19937_64 rng(Mix(o.seed + 4, Mix(r, kind * 1000 + k)));
              std::vector<std::size_t> order(n);
              std::iota(order.begin(), order.end(), std::size_t{0});
              std::shuffle(order.begin(), order.end(), rng);
              std::vector<double> Xq = Gather(d.X, rep.split.test, {});
              const auto corrupted = static_cast<std::size_t>(std::lround(ratio * static_cast<double>(n)));
              for (std::size_t j = 0; j < corrupted; ++j) {
                const std::size_t i = order[j];
                const std::size_t sensor =
                    std::uniform_int_distribution<std::size_t>(0, features::kImpactSensorCount - 1)(rng);
                const std::size_t variant = kind < 2 ? kind : std::uniform_int_distribution<std::size_t>(0, 1)(rng);
                const double* src = d.corrupted[variant][sensor].data() + rep.split.test[i] * kDim;
                std::copy_n(src, kDim, Xq.data() + i * kDim);
              }
              const auto p = Probabilities(*rep.forest, Xq, kDim, C);
              const double acc = Accuracy(p, rep.y_test, C), mem = MemoryAccuracy(p, rep.y_test, C, o.memory);
              const std::lock_guard<std::mutex> lock(mu);
              a_rf[kind][k].push_back(acc);
              a_mem[kind][k].push_back(mem);
            }
        },
        [&](std::size_t done, std::size_t total) { progress("corruption study", done, total); });
    for (std::size_t kind = 0; kind < 3; ++kind)
      for (std::size_t k = 0; k < ratios; ++k)
        res.corruption[kind].push_back({o.corruption_ratios[k], Summarise(a_rf[kind][k]), Summarise(a_mem[kind][k])});
    res.studies_run.push_back("corruption");
  }

  if (Wants(o, "trials")) {
    // Whole trials held out: the test runs' material batch, moisture and room never in training.
    std::vector<double> acc(RS), mem(RS);
    eval::ParallelFor(
        RS, o.threads,
        [&](std::size_t r) {
          const Split split = MakeImpactPadSplit(d, o.test_groups_per_class, Mix(o.seed + 5, r), true);
          const auto model =
              Fit(ForestParams(o, Mix(o.seed + 1, r)), Gather(d.X, split.train, {}), kDim, Labels(d, split.train), C);
          const auto p = Probabilities(*model, Gather(d.X, split.test, {}), kDim, C);
          const auto y = Labels(d, split.test);
          acc[r] = Accuracy(p, y, C);
          mem[r] = MemoryAccuracy(p, y, C, o.memory);
        },
        [&](std::size_t done, std::size_t total) { progress("held-out trial study", done, total); });
    res.trial_rf = Summarise(acc);
    res.trial_memory = Summarise(mem);
    res.studies_run.push_back("trials");
  }

  if (Wants(o, "sensors")) {
    std::vector<std::vector<std::size_t>> subsets;
    for (std::size_t s = 0; s < features::kImpactSensorCount; ++s) subsets.push_back({s});
    for (std::size_t s = 0; s < features::kImpactSensorCount; ++s) {
      std::vector<std::size_t> v;
      for (std::size_t t = 0; t < features::kImpactSensorCount; ++t)
        if (t != s) v.push_back(t);
      subsets.push_back(v);
    }
    subsets.push_back({0, 1, 2, 3});
    std::vector<std::vector<double>> acc(subsets.size(), std::vector<double>(RS));
    eval::ParallelFor(
        subsets.size() * RS, o.threads,
        [&](std::size_t job) {
          const std::size_t k = job / RS, r = job % RS;
          std::vector<std::size_t> cols;
          for (const std::size_t s : subsets[k])
            for (std::size_t c = features::kImpactSensorFeatureBegin[s]; c < features::kImpactSensorFeatureBegin[s + 1];
                 ++c)
              cols.push_back(c);
          const Split split = MakeImpactPadSplit(d, o.test_groups_per_class, Mix(o.seed, r));
          const auto model = Fit(ForestParams(o, Mix(o.seed + 1, r)), Gather(d.X, split.train, cols), cols.size(),
                                 Labels(d, split.train), C);
          acc[k][r] =
              Accuracy(Probabilities(*model, Gather(d.X, split.test, cols), cols.size(), C), Labels(d, split.test), C);
        },
        [&](std::size_t done, std::size_t total) { progress("sensor-subset study", done, total); });
    for (std::size_t k = 0; k < subsets.size(); ++k) {
      std::string name;
      for (const std::size_t s : subsets[k])
        name += (name.empty() ? "" : " + ") + std::string(features::kImpactSensorNames[s]);
      if (subsets[k].size() == features::kImpactSensorCount) name = "all four";
      res.sensors.push_back({name, subsets[k], Summarise(acc[k])});
    }
    res.studies_run.push_back("sensors");
  }

  if (Wants(o, "pca")) {
    if (o.pca_dims < 1 || o.pca_dims > kDim)
      throw std::invalid_argument(fmt::format("pca_dims {} is outside 1..{}", o.pca_dims, kDim));
    std::vector<double> acc(RS), full(RS), explained(RS);
    eval::ParallelFor(
        RS, o.threads,
        [&](std::size_t r) {
          const Split split = MakeImpactPadSplit(d, o.test_groups_per_class, Mix(o.seed, r));
          const auto Xtr = Gather(d.X, split.train, {}), Xte = Gather(d.X, split.test, {});
          const auto ytr = Labels(d, split.train), yte = Labels(d, split.test);
          // Standardise on the training rows, principal axes of their covariance (Eigen).
          const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(
              Xtr.data(), static_cast<Eigen::Index>(ytr.size()), static_cast<Eigen::Index>(kDim));
          const Eigen::RowVectorXd mean = A.colwise().mean();
          Eigen::MatrixXd Z = A.rowwise() - mean;
          Eigen::RowVectorXd sd = (Z.array().square().colwise().sum() / static_cast<double>(Z.rows())).sqrt();
          for (Eigen::Index c = 0; c < sd.size(); ++c)
            if (!(sd(c) > 0)) sd(c) = 1;
          Z = Z.array().rowwise() / sd.array();
          const Eigen::MatrixXd cov = (Z.transpose() * Z) / static_cast<double>(Z.rows());
          const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
          const auto k = static_cast<Eigen::Index>(o.pca_dims);
          const Eigen::MatrixXd W = eig.eigenvectors().rightCols(k);  // eigenvalues ascending
          explained[r] = eig.eigenvalues().tail(k).sum() / eig.eigenvalues().sum();
          const auto project = [&](const std::vector<double>& X, std::size_t n) {
            const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> B(
                X.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(kDim));
            const Eigen::MatrixXd P = ((B.rowwise() - mean).array().rowwise() / sd.array()).matrix() * W;
            std::vector<double> out(n * o.pca_dims);
            for (std::size_t i = 0; i < n; ++i)
              for (std::size_t c = 0; c < o.pca_dims; ++c)
                out[i * o.pca_dims + c] = P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c));
            return out;
          };
          const auto model = Fit(ForestParams(o, Mix(o.seed + 1, r)), project(Xtr, ytr.size()), o.pca_dims, ytr, C);
          acc[r] = Accuracy(Probabilities(*model, project(Xte, yte.size()), o.pca_dims, C), yte, C);
          if (!reps[r].rf_p.empty()) {
            full[r] = reps[r].rf;  // the comparison's forest on the same split
          } else {
            const auto all = Fit(ForestParams(o, Mix(o.seed + 1, r)), Xtr, kDim, ytr, C);
            full[r] = Accuracy(Probabilities(*all, Xte, kDim, C), yte, C);
          }
        },
        [&](std::size_t done, std::size_t total) { progress("PCA study", done, total); });
    res.pca_accuracy = Summarise(acc);
    res.full_accuracy_same_splits = Summarise(full);
    res.pca_explained = Summarise(explained).mean;
    res.pca_dims = o.pca_dims;
    res.studies_run.push_back("pca");
  }

  if (Wants(o, "open_set")) {
    // Never-seen terrain (docs/open_set.md): each terrain in turn left out of training, the unknown
    // score of every recipe model (calibrated on training runs only, smoothed over 10 consecutive
    // impacts) on the method's random forest; an impact is a window, a run its group, its onset its time.
    WindowSet ws;
    ws.num_features = kDim;
    ws.features = d.X;
    ws.label = d.y;
    constexpr double kRateHz = 1000.0;  // the onset's clock: ms
    for (const auto& pt : d.points) {
      ws.run.push_back(static_cast<std::uint32_t>(pt.group));
      ws.partition.push_back(static_cast<std::uint32_t>(pt.group));
      ws.partition_label.push_back(pt.terrain);
      ws.start.push_back(static_cast<std::size_t>(std::llround(std::max(0.0, pt.onset_s) * kRateHz)));
      ws.length.push_back(1);
    }
    // The rig's cadence, for the learning curve's seconds: the mean time between consecutive impacts of a run.
    double interval_sum = 0.0;
    std::size_t intervals = 0;
    for (std::size_t i = 1; i < d.points.size(); ++i) {
      if (d.points[i].group != d.points[i - 1].group) continue;
      interval_sum += d.points[i].onset_s - d.points[i - 1].onset_s;
      ++intervals;
    }
    const double mean_interval_s = intervals == 0 ? 0.0 : interval_sum / static_cast<double>(intervals);
    Recipe recipe;
    recipe.name = "impact_pad";
    recipe.source = "recipes/impact_pad.toml";
    recipe.classes = d.classes;
    recipe.clock_rate_hz = kRateHz;
    recipe.evaluation.seed = o.seed;
    OpenSetOptions so;
    so.threads = o.threads;
    so.progress = o.progress;
    auto forest = ForestParams(o, Mix(o.seed + 7, 0));
    forest.threads = o.threads;  // the folds run one after the other
    res.open_set = RunOpenSetOnWindows(
        recipe, ws, forest,
        fmt::format("the simulated impact-pad protocol ({} impacts, {} runs, an impact every {:.2f} s)", d.rows(),
                    d.num_groups, mean_interval_s),
        "impacts (81 features)", so);
    res.studies_run.push_back("open_set");
  }
  res.studies_s = Seconds(t_all);
  return res;
}

}  // namespace underfoot::pipelines
