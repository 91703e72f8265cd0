#include "underfoot/eval/foot_force_eval.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "underfoot/core/random.hpp"
#include "underfoot/models/descriptor_fusion.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/train/knn_train.hpp"

namespace underfoot::eval {
namespace {

using features::Descriptor;
using features::DescriptorName;
using models::train::LabelledSet;

struct ClassRows {
  std::vector<std::size_t> first_trial;   // rows of the class's first trial, in time order
  std::vector<std::size_t> later_trials;  // rows of its other trials
};

std::vector<ClassRows> GroupRows(const FootForceStrides& s) {
  std::vector<ClassRows> out(s.classes.size());
  std::vector<int> first_trial(s.classes.size(), -1);
  for (std::size_t r = 0; r < s.rows(); ++r) {
    const auto c = static_cast<std::size_t>(s.labels[r]);
    if (first_trial[c] < 0) first_trial[c] = s.trials[r];
    (s.trials[r] == first_trial[c] ? out[c].first_trial : out[c].later_trials).push_back(r);
  }
  return out;
}

struct Split {
  std::vector<std::size_t> train, test;
};

/// n_train training and n_test test rows of class c: training from its first trial, test from its
/// later trials, or, with a single trial, the first n_train strides then the next n_test.
Split TakeRows(const FootForceStrides& s, const std::vector<ClassRows>& groups, std::size_t c, std::size_t n_train,
               std::size_t n_test, const char* protocol, std::vector<std::string>& notes) {
  const ClassRows& g = groups[c];
  Split out;
  if (!g.later_trials.empty()) {
    if (g.first_trial.size() < n_train || g.later_trials.size() < n_test) {
      throw std::invalid_argument(
          fmt::format("{}: surface '{}' has {} training strides (first trial) and {} test strides (later trials); the "
                      "protocol needs "
                      "{} and {}. Record or simulate longer walks, or lower the counts.",
                      protocol, s.classes[c], g.first_trial.size(), g.later_trials.size(), n_train, n_test));
    }
    out.train.assign(g.first_trial.begin(), g.first_trial.begin() + static_cast<std::ptrdiff_t>(n_train));
    out.test.assign(g.later_trials.begin(), g.later_trials.begin() + static_cast<std::ptrdiff_t>(n_test));
    return out;
  }
  if (g.first_trial.size() < n_train + n_test) {
    throw std::invalid_argument(fmt::format(
        "{}: surface '{}' has a single trial of {} strides; the protocol needs {} training + {} test strides.",
        protocol, s.classes[c], g.first_trial.size(), n_train, n_test));
  }
  const std::string note =
      fmt::format("'{}' has a single trial: split in time (first strides train, later test)", s.classes[c]);
  if (std::find(notes.begin(), notes.end(), note) == notes.end()) notes.push_back(note);
  out.train.assign(g.first_trial.begin(), g.first_trial.begin() + static_cast<std::ptrdiff_t>(n_train));
  out.test.assign(g.first_trial.begin() + static_cast<std::ptrdiff_t>(n_train),
                  g.first_trial.begin() + static_cast<std::ptrdiff_t>(n_train + n_test));
  return out;
}

std::span<const double> RowSpan(const FootForceStrides& s, Descriptor d, std::size_t r) { return {s.Row(d, r), s.dim}; }

}  // namespace

const MultiClassResult& FootForceEvaluation::Find(const std::string& name) const {
  for (const auto& m : multiclass) {
    if (m.name == name) return m;
  }
  throw std::out_of_range("FootForceEvaluation: no result named '" + name + "'");
}

FootForceEvaluation EvaluateFootForce(const FootForceStrides& s, const FootForceProtocol& p,
                                      const ProgressFn& progress) {
  if (s.classes.size() < 2) throw std::invalid_argument("evaluate: need strides of at least two surfaces");
  if (s.classes.size() > models::kMaxClasses) {
    throw std::invalid_argument(
        fmt::format("evaluate: {} surfaces, the kNN takes at most {}", s.classes.size(), models::kMaxClasses));
  }
  if (p.multi_k == 0 || p.multi_k > models::kMaxK) throw std::invalid_argument("evaluate: multi_k out of range");
  for (const auto k : p.ks) {
    if (k == 0 || k > models::kMaxK)
      throw std::invalid_argument(fmt::format("evaluate: k = {} out of 1..{}", k, models::kMaxK));
  }
  FootForceEvaluation e;
  e.protocol = p;
  e.classes = s.classes;
  e.dim = s.dim;
  e.points = s.points;
  const auto groups = GroupRows(s);
  const std::size_t nc = s.classes.size();
  const auto report = [&](const std::string& stage, std::size_t done, std::size_t total) {
    if (progress) progress(stage, done, total);
  };

  // (a) binary one-vs-one.
  const auto pos_it = std::find(s.classes.begin(), s.classes.end(), p.positive);
  if (pos_it == s.classes.end()) {
    throw std::invalid_argument(fmt::format("evaluate: the positive surface '{}' is not in the recording", p.positive));
  }
  const auto pos = static_cast<std::size_t>(pos_it - s.classes.begin());
  const Split pos_split =
      TakeRows(s, groups, pos, p.binary_train_per_class, p.binary_test_per_class, "one-vs-one", e.notes);
  const std::size_t binary_total = (nc - 1) * p.descriptors.size();
  std::size_t binary_done = 0;
  for (std::size_t neg = 0; neg < nc; ++neg) {
    if (neg == pos) continue;
    const Split neg_split =
        TakeRows(s, groups, neg, p.binary_train_per_class, p.binary_test_per_class, "one-vs-one", e.notes);
    for (const Descriptor d : p.descriptors) {
      LabelledSet train(s.dim, 2);
      for (const auto r : pos_split.train) train.Add(RowSpan(s, d, r), 1);
      for (const auto r : neg_split.train) train.Add(RowSpan(s, d, r), 0);
      const auto view = train.View();
      for (const auto k : p.ks) {
        if (k > train.rows()) {
          throw std::invalid_argument(
              fmt::format("evaluate: k = {} exceeds the {} training strides of the one-vs-one pair {} / {}", k,
                          train.rows(), s.classes[pos], s.classes[neg]));
        }
        BinaryCounts counts;
        std::array<double, 2> proba{};
        for (const auto* test : {&pos_split.test, &neg_split.test}) {
          for (const auto r : *test) {
            const bool predicted_pos = models::KnnPredictProba(view, k, RowSpan(s, d, r), proba) == 1;
            counts.Add(test == &pos_split.test, predicted_pos);
          }
        }
        e.binary.push_back({s.classes[neg], d, k, counts});
      }
      report("(a) one-vs-one", ++binary_done, binary_total);
    }
  }

  // (b)-(d) multi-class one-vs-all on the same split.
  std::vector<Split> splits;
  for (std::size_t c = 0; c < nc; ++c) {
    splits.push_back(TakeRows(s, groups, c, p.multi_train_per_class, p.multi_test_per_class, "one-vs-all", e.notes));
  }
  std::vector<std::pair<std::size_t, std::int32_t>> test_rows;  // (row, truth)
  for (std::size_t c = 0; c < nc; ++c) {
    for (const auto r : splits[c].test) test_rows.emplace_back(r, static_cast<std::int32_t>(c));
  }
  const std::size_t nd = p.descriptors.size();
  // Vote shares per test row: [row][descriptor][class], for the fused (k = multi_k) and online (k = 1) classifiers.
  std::vector<double> votes_knn(test_rows.size() * nd * nc), votes_online(test_rows.size() * nd * nc);
  std::vector<double> proba(nc);
  for (std::size_t di = 0; di < nd; ++di) {
    const Descriptor d = p.descriptors[di];
    LabelledSet train(s.dim, nc);
    for (std::size_t c = 0; c < nc; ++c) {
      for (const auto r : splits[c].train) train.Add(RowSpan(s, d, r), static_cast<std::int32_t>(c));
    }
    const auto view = train.View();
    std::vector<std::size_t> used_ks = p.ks;
    used_ks.push_back(p.multi_k);
    for (const auto k : used_ks) {
      if (k > train.rows()) {
        throw std::invalid_argument(fmt::format(
            "evaluate: k = {} exceeds the {} training strides of the one-vs-all protocol", k, train.rows()));
      }
    }
    std::vector<double> acc_by_k;
    for (const auto k : p.ks) {
      ConfusionMatrix cm(nc);
      for (const auto& [r, truth] : test_rows) cm.Add(truth, models::KnnPredictProba(view, k, RowSpan(s, d, r), proba));
      acc_by_k.push_back(cm.MeanDiagonalAccuracy());
    }
    e.multi_accuracy_by_k.push_back(acc_by_k);
    ConfusionMatrix cm(nc);
    const LabelledSet refs = models::train::ReferencePatterns(train, s.classes);
    const auto ref_view = refs.View();
    ConfusionMatrix online(nc);
    for (std::size_t t = 0; t < test_rows.size(); ++t) {
      const auto [r, truth] = test_rows[t];
      std::span<double> out_knn(votes_knn.data() + (t * nd + di) * nc, nc);
      cm.Add(truth, models::KnnPredictProba(view, p.multi_k, RowSpan(s, d, r), out_knn));
      std::span<double> out_online(votes_online.data() + (t * nd + di) * nc, nc);
      online.Add(truth, models::KnnPredictProba(ref_view, 1, RowSpan(s, d, r), out_online));
    }
    e.multiclass.push_back({std::string(DescriptorName(d)), p.multi_k, cm});
    e.multiclass.push_back({"online_" + std::string(DescriptorName(d)), 1, online});
    report("(b) one-vs-all", di + 1, nd);
  }
  core::SplitMix64 rng(p.seed);
  ConfusionMatrix fused(nc), online_fused(nc);
  for (std::size_t t = 0; t < test_rows.size(); ++t) {
    const auto truth = test_rows[t].second;
    fused.Add(truth, models::FuseDescriptorVotes({votes_knn.data() + t * nd * nc, nd * nc}, nc, rng, proba));
    online_fused.Add(truth, models::FuseDescriptorVotes({votes_online.data() + t * nd * nc, nd * nc}, nc, rng, proba));
  }
  e.multiclass.push_back({"fused", p.multi_k, fused});
  e.multiclass.push_back({"online_fused", 1, online_fused});
  report("(c) fused", 1, 1);

  // Mean and spread of the training curves per class, every descriptor (for the report).
  for (std::size_t d = 0; d < features::kNumDescriptors; ++d) {
    e.class_mean_curves[d].assign(nc, std::vector<double>(s.dim, 0.0));
    e.class_std_curves[d].assign(nc, std::vector<double>(s.dim, 0.0));
    for (std::size_t c = 0; c < nc; ++c) {
      const auto& rows = splits[c].train;
      auto& mean = e.class_mean_curves[d][c];
      auto& sd = e.class_std_curves[d][c];
      for (const auto r : rows) {
        for (std::size_t j = 0; j < s.dim; ++j) mean[j] += s.Row(static_cast<Descriptor>(d), r)[j];
      }
      for (auto& m : mean) m /= static_cast<double>(rows.size());
      for (const auto r : rows) {
        for (std::size_t j = 0; j < s.dim; ++j) {
          const double diff = s.Row(static_cast<Descriptor>(d), r)[j] - mean[j];
          sd[j] += diff * diff;
        }
      }
      for (auto& v : sd) v = std::sqrt(v / static_cast<double>(rows.size() > 1 ? rows.size() - 1 : 1));
    }
  }
  return e;
}

std::string FormatFootForceTables(const FootForceEvaluation& e) {
  std::string out;
  auto it = std::back_inserter(out);
  const auto& p = e.protocol;
  fmt::format_to(it, "(a) Binary one-vs-one: '{}' positive vs each surface; {} + {} training, {} + {} test strides\n",
                 p.positive, p.binary_train_per_class, p.binary_train_per_class, p.binary_test_per_class,
                 p.binary_test_per_class);
  fmt::format_to(it, "    accuracy % / precision %\n");
  fmt::format_to(it, "    {:<26}{:<6}", "negative surface", "desc");
  for (const auto k : p.ks) fmt::format_to(it, "{:>13}", fmt::format("k={}", k));
  fmt::format_to(it, "\n");
  for (std::size_t i = 0; i < e.binary.size(); i += p.ks.size()) {
    const auto& first = e.binary[i];
    fmt::format_to(it, "    {:<26}{:<6}", first.negative, DescriptorName(first.descriptor));
    for (std::size_t j = 0; j < p.ks.size(); ++j) {
      const auto& b = e.binary[i + j].counts;
      fmt::format_to(it, "{:>13}", fmt::format("{:.1f}/{:.1f}", 100 * b.Accuracy(), 100 * b.Precision()));
    }
    fmt::format_to(it, "\n");
  }
  fmt::format_to(it,
                 "\n(b) Multi-class one-vs-all: {} training, {} test strides per surface; accuracy = mean diagonal %\n",
                 p.multi_train_per_class, p.multi_test_per_class);
  fmt::format_to(it, "    {:<6}", "desc");
  for (const auto k : p.ks) fmt::format_to(it, "{:>8}", fmt::format("k={}", k));
  fmt::format_to(it, "\n");
  for (std::size_t di = 0; di < p.descriptors.size(); ++di) {
    fmt::format_to(it, "    {:<6}", DescriptorName(p.descriptors[di]));
    for (const double a : e.multi_accuracy_by_k[di]) fmt::format_to(it, "{:>8.1f}", 100 * a);
    fmt::format_to(it, "\n");
  }
  const auto print_matrix = [&](const MultiClassResult& m, const std::string& title) {
    fmt::format_to(it, "\n    {} (k={}): accuracy {:.1f} %, average precision {:.1f} %\n", title, m.k,
                   100 * m.confusion.MeanDiagonalAccuracy(), 100 * m.confusion.AveragePrecision());
    fmt::format_to(it, "    {:<26}", "true \\ predicted %");
    for (std::size_t c = 0; c < e.classes.size(); ++c) fmt::format_to(it, "{:>7}", fmt::format("[{}]", c));
    fmt::format_to(it, "{:>9}\n", "precis.");
    for (std::size_t r = 0; r < e.classes.size(); ++r) {
      fmt::format_to(it, "    {:<26}", fmt::format("[{}] {}", r, e.classes[r]));
      for (std::size_t c = 0; c < e.classes.size(); ++c)
        fmt::format_to(it, "{:>7.1f}", 100 * m.confusion.RowNormalised(r, c));
      fmt::format_to(it, "{:>9.1f}\n", 100 * m.confusion.Precision(r));
    }
  };
  for (const auto d : p.descriptors) {
    const std::string name(DescriptorName(d));
    print_matrix(e.Find(name), "confusion " + name);
  }
  fmt::format_to(it, "\n(c) Fused descriptor (four kNN, k={}):", p.multi_k);
  print_matrix(e.Find("fused"), "fused");
  double best_single = 0.0;
  std::string best_name;
  for (const auto d : p.descriptors) {
    const double a = e.Find(std::string(DescriptorName(d))).confusion.MeanDiagonalAccuracy();
    if (a > best_single) {
      best_single = a;
      best_name = DescriptorName(d);
    }
  }
  fmt::format_to(it,
                 "    fused {:.1f} % vs best single descriptor ({}) {:.1f} %   [published: fused 90.4 %, AP 91.49 %, "
                 "single 64-74 %]\n",
                 100 * e.Find("fused").confusion.MeanDiagonalAccuracy(), best_name, 100 * best_single);
  fmt::format_to(it,
                 "\n(d) Online recognizer (k=1 against one reference pattern per surface), same test strides:\n    ");
  for (const auto d : p.descriptors) {
    const std::string name = "online_" + std::string(DescriptorName(d));
    fmt::format_to(it, "{} {:.1f} %   ", DescriptorName(d), 100 * e.Find(name).confusion.MeanDiagonalAccuracy());
  }
  fmt::format_to(it, "fused {:.1f} %\n", 100 * e.Find("online_fused").confusion.MeanDiagonalAccuracy());
  for (const auto& n : e.notes) fmt::format_to(it, "note: {}\n", n);
  return out;
}

nlohmann::json FootForceEvaluationToJson(const FootForceEvaluation& e) {
  using nlohmann::json;
  const auto& p = e.protocol;
  json j;
  j["classes"] = e.classes;
  j["feature_dim"] = e.dim;
  j["points_per_foot"] = e.points;
  json descs = json::array();
  for (const auto d : p.descriptors) descs.push_back(std::string(DescriptorName(d)));
  j["protocol"] = {{"positive", p.positive},
                   {"binary_train_per_class", p.binary_train_per_class},
                   {"binary_test_per_class", p.binary_test_per_class},
                   {"multi_train_per_class", p.multi_train_per_class},
                   {"multi_test_per_class", p.multi_test_per_class},
                   {"ks", p.ks},
                   {"multi_k", p.multi_k},
                   {"descriptors", descs},
                   {"seed", p.seed}};
  json binary = json::array();
  for (const auto& b : e.binary) {
    binary.push_back({{"negative", b.negative},
                      {"descriptor", std::string(DescriptorName(b.descriptor))},
                      {"k", b.k},
                      {"accuracy", b.counts.Accuracy()},
                      {"precision", b.counts.Precision()},
                      {"tp", b.counts.tp},
                      {"tn", b.counts.tn},
                      {"fp", b.counts.fp},
                      {"fn", b.counts.fn}});
  }
  j["one_vs_one"] = binary;
  json by_k = json::object();
  for (std::size_t di = 0; di < p.descriptors.size(); ++di)
    by_k[std::string(DescriptorName(p.descriptors[di]))] = e.multi_accuracy_by_k[di];
  j["one_vs_all_accuracy_by_k"] = by_k;
  json multi = json::object();
  for (const auto& m : e.multiclass) {
    json counts = json::array(), normalised = json::array(), precision = json::array();
    for (std::size_t r = 0; r < e.classes.size(); ++r) {
      json row = json::array(), nrow = json::array();
      for (std::size_t c = 0; c < e.classes.size(); ++c) {
        row.push_back(m.confusion.Count(r, c));
        nrow.push_back(m.confusion.RowNormalised(r, c));
      }
      counts.push_back(row);
      normalised.push_back(nrow);
      precision.push_back(m.confusion.Precision(r));
    }
    multi[m.name] = {{"k", m.k},
                     {"accuracy", m.confusion.MeanDiagonalAccuracy()},
                     {"average_precision", m.confusion.AveragePrecision()},
                     {"precision", precision},
                     {"confusion_counts", counts},
                     {"confusion_row_normalised", normalised}};
  }
  j["multiclass"] = multi;
  j["notes"] = e.notes;
  return j;
}

}  // namespace underfoot::eval
