#include "underfoot/pipelines/recipe_features.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "underfoot/eval/parallel.hpp"

namespace underfoot::pipelines {

namespace {
std::string BandName(double v) { return fmt::format("{:g}", v); }
}  // namespace

FeaturePlan::FeaturePlan(const Recipe& recipe) : recipe_(&recipe) {
  std::vector<std::size_t> spectral_uses(recipe.channel_names.size(), 0);
  for (const auto& b : recipe.features) {
    const bool spectral =
        b.kind == FeatureBlock::Kind::kBands ||
        (b.kind == FeatureBlock::Kind::kStats &&
         std::find(b.stats.begin(), b.stats.end(), features::WindowStat::kSpectralCentroid) != b.stats.end());
    if (spectral) {
      for (const std::size_t c : b.channels) ++spectral_uses[c];
    }
  }
  spectral_slot_.assign(recipe.channel_names.size(), 0);
  for (std::size_t c = 0; c < spectral_uses.size(); ++c) {
    if (spectral_uses[c] >= 2) spectral_slot_[c] = num_spectral_slots_++;
  }
  for (const auto& b : recipe.features) {
    std::vector<features::FrequencyBand> bands;
    switch (b.kind) {
      case FeatureBlock::Kind::kStats:
        for (const std::size_t c : b.channels) {
          for (const auto s : b.stats) {
            names_.push_back(fmt::format("{}.{}", recipe.channel_names[c], features::WindowStatName(s)));
            streams_.push_back(recipe.channel_streams[c]);
            keys_.push_back({recipe.channel_names[c], std::string(features::WindowStatName(s))});
          }
          if (std::find(b.stats.begin(), b.stats.end(), features::WindowStat::kSpectralCentroid) != b.stats.end()) {
            max_nfft_ = std::max(max_nfft_, features::ResolveNfft(0, recipe.window_samples));
          }
        }
        break;
      case FeatureBlock::Kind::kBands:
        for (const auto& [lo, hi] : b.bands_hz) bands.push_back({lo, hi});
        for (const std::size_t c : b.channels) {
          for (const auto& [lo, hi] : b.bands_hz) {
            names_.push_back(fmt::format("{}.band_{}_{}", recipe.channel_names[c], BandName(lo), BandName(hi)));
            streams_.push_back(recipe.channel_streams[c]);
            keys_.push_back({recipe.channel_names[c], fmt::format("band_{}_{}", BandName(lo), BandName(hi))});
          }
        }
        max_nfft_ = std::max(max_nfft_, b.nfft);
        break;
      case FeatureBlock::Kind::kCorrelations:
        for (const auto& [a, c] : b.pairs) {
          names_.push_back(fmt::format("corr.{}.{}", recipe.channel_names[a], recipe.channel_names[c]));
          streams_.push_back(recipe.channel_streams[a] | recipe.channel_streams[c]);
          keys_.push_back({"corr", "corr"});
        }
        break;
      case FeatureBlock::Kind::kCurves:
        for (const std::size_t c : b.channels) {
          for (const auto d : b.curves) {
            for (std::size_t i = 0; i < b.curve_points; ++i) {
              names_.push_back(fmt::format("{}.{}_curve_{}", recipe.channel_names[c], features::DescriptorName(d), i));
              streams_.push_back(recipe.channel_streams[c]);
              keys_.push_back({recipe.channel_names[c], std::string(features::DescriptorName(d))});
            }
          }
        }
        break;
    }
    bands_.push_back(std::move(bands));
  }
}

std::vector<std::size_t> FeaturePlan::Columns(std::uint32_t present) const {
  std::vector<std::size_t> out;
  for (std::size_t f = 0; f < streams_.size(); ++f) {
    if ((streams_[f] & present) == streams_[f]) out.push_back(f);
  }
  return out;
}

FeaturePlan::Scratch FeaturePlan::MakeScratch() const {
  Scratch s;
  const std::size_t per_slot = features::SpectralScratchSize(std::max<std::size_t>(max_nfft_, 2));
  s.fft.resize(per_slot * num_spectral_slots_);
  for (std::size_t i = 0; i < num_spectral_slots_; ++i) {
    s.spectral.emplace_back(std::span<features::Complex<double>>(s.fft.data() + i * per_slot, per_slot));
  }
  std::size_t most = 0;
  for (const auto& b : recipe_->features) most = std::max({most, b.stats.size(), b.bands_hz.size()});
  s.values.resize(most);
  return s;
}

void FeaturePlan::Compute(std::span<const std::span<const double>> window, std::span<double> out,
                          Scratch& scratch) const {
  const Recipe& r = *recipe_;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t f = 0;
  const auto fail = [&](std::size_t feature, const core::Error& e) {
    throw std::runtime_error(fmt::format("feature {}: {}", names_[feature], e.message));
  };
  // A new window at the same addresses: no spectrum kept from the last one may be read.
  for (auto& s : scratch.spectral) s.ForgetSpectrum();
  for (std::size_t bi = 0; bi < r.features.size(); ++bi) {
    const FeatureBlock& b = r.features[bi];
    switch (b.kind) {
      case FeatureBlock::Kind::kStats: {
        const features::SpectralConfig sc{r.clock_rate_hz, 0, features::SpectralWindow::kRectangular};
        for (const std::size_t c : b.channels) {
          const auto x = window[c];
          const std::span<double> vals(scratch.values.data(), b.stats.size());
          if (x.empty()) {
            std::fill(out.begin() + static_cast<std::ptrdiff_t>(f),
                      out.begin() + static_cast<std::ptrdiff_t>(f + b.stats.size()), kNaN);
          } else {
            const auto res =
                features::ComputeWindowStats<double>(x, b.stats, vals, sc, scratch.spectral[spectral_slot_[c]]);
            if (!res) fail(f, res.error());
            std::copy(vals.begin(), vals.end(), out.begin() + static_cast<std::ptrdiff_t>(f));
          }
          f += b.stats.size();
        }
        break;
      }
      case FeatureBlock::Kind::kBands: {
        const features::SpectralConfig sc{
            r.clock_rate_hz, b.nfft, b.hann ? features::SpectralWindow::kHann : features::SpectralWindow::kRectangular};
        const auto& bands = bands_[bi];
        for (const std::size_t c : b.channels) {
          const auto x = window[c];
          auto dst = out.subspan(f, bands.size());
          if (x.empty()) {
            std::fill(dst.begin(), dst.end(), kNaN);
          } else {
            const auto res = features::BandEnergies<double>(x, sc, bands, dst, scratch.spectral[spectral_slot_[c]]);
            if (!res) fail(f, res.error());
            if (b.log) {
              for (double& v : dst) v = std::log(v + 1e-12);
            }
          }
          f += bands.size();
        }
        break;
      }
      case FeatureBlock::Kind::kCurves:
        for (const std::size_t c : b.channels) {
          for (const auto d : b.curves) {
            auto dst = out.subspan(f, b.curve_points);
            if (window[c].empty()) {
              std::fill(dst.begin(), dst.end(), kNaN);
            } else {
              const auto res = features::DescriptorCurve<double>(window[c], d, b.curve_window, dst);
              if (!res) fail(f, res.error());
            }
            f += b.curve_points;
          }
        }
        break;
      case FeatureBlock::Kind::kCorrelations:
        for (const auto& [a, c] : b.pairs) {
          if (window[a].empty() || window[c].empty()) {
            out[f] = kNaN;
          } else {
            const auto res = features::PearsonCorrelation<double>(window[a], window[c]);
            if (!res) fail(f, res.error());
            out[f] = *res;
          }
          ++f;
        }
        break;
    }
  }
}

std::vector<SegmentCut> CutSegments(const Recipe& recipe, const RunSignals& run, std::size_t begin, std::size_t end,
                                    core::SegmenterCounters* counters) {
  auto segmenter = core::Segmenter::Make(recipe.segments.config);
  if (!segmenter) throw std::invalid_argument(segmenter.error().message);  // ParseRecipe checked it
  const bool keyed = !recipe.segments.windows();
  const std::vector<double>& key = run.channels[recipe.segments.key];
  if (keyed && key.size() < end) {
    throw DataError(fmt::format("run {}: the segments' key channel {} has no samples", run.info.name,
                                recipe.channel_names[recipe.segments.key]));
  }
  std::vector<SegmentCut> cuts;
  for (std::size_t k = begin; k < end; ++k) {
    const core::Segment s = segmenter->Step(keyed ? key[k] : 0.0);
    if (s) cuts.push_back({k + 1 - s.lag - s.length, s.length});
  }
  if (counters != nullptr) *counters = segmenter->counters();
  return cuts;
}

WindowSet ExtractRunWindows(const Recipe& recipe, const FeaturePlan& plan, const RunSignals& run) {
  const std::size_t P = recipe.partition_samples;
  // Lay out the windows first, then compute their features.
  WindowSet ws;
  ws.num_features = plan.size();
  // Prefix count of invalid samples: a window is valid when it holds none.
  std::vector<std::size_t> bad(run.length + 1, 0);
  for (std::size_t k = 0; k < run.length; ++k) bad[k + 1] = bad[k] + (run.valid[k] == 0 ? 1 : 0);
  // Fixed windows start afresh in every partition; strides and contacts are cut over the whole run,
  // and one that crosses a partition boundary belongs to neither partition (it is dropped).
  std::vector<SegmentCut> run_cuts;
  if (!recipe.segments.windows()) run_cuts = CutSegments(recipe, run, 0, run.length, &ws.segmenter);
  std::size_t next_cut = 0;
  std::uint32_t partition_id = 0;
  for (std::size_t p0 = 0; p0 < run.length; p0 += P, ++partition_id) {
    const std::size_t p1 = std::min(p0 + P, run.length);
    std::vector<SegmentCut> cuts;
    if (recipe.segments.windows()) {
      cuts = CutSegments(recipe, run, p0, p1);
    } else {
      for (; next_cut < run_cuts.size() && run_cuts[next_cut].start < p1; ++next_cut) {
        if (run_cuts[next_cut].start + run_cuts[next_cut].length <= p1) {
          cuts.push_back(run_cuts[next_cut]);
        } else {
          ++ws.dropped_across;
        }
      }
    }
    // A window's class: the run's, or (per-sample labels) the label at its last sample.
    std::vector<std::size_t> votes(recipe.classes.size(), 0);
    for (const auto& [s, L] : cuts) {
      if (bad[s + L] != bad[s]) {
        ++ws.dropped_invalid;
        continue;
      }
      const std::int32_t label = run.info.label >= 0 ? run.info.label : run.labels[s + L - 1];
      if (label < 0) {
        ++ws.dropped_unlabelled;
        continue;
      }
      ++votes[static_cast<std::size_t>(label)];
      ws.label.push_back(label);
      ws.run.push_back(0);
      ws.partition.push_back(partition_id);
      ws.start.push_back(s);
      ws.length.push_back(L);
    }
    // The partition's class (stratification): the class of most of its windows.
    ws.partition_label.push_back(
        static_cast<std::int32_t>(std::max_element(votes.begin(), votes.end()) - votes.begin()));
  }
  if (ws.num_features != 0 && ws.rows() > kMaxWindowFeatureValues / ws.num_features) {
    throw DataError(fmt::format(
        "run {}: {} windows x {} features is more than {} feature values (windows.hop_s = {} s and the "
        "[[features]] of {}; docs/recipes.md, Bounds)",
        run.info.name, ws.rows(), ws.num_features, kMaxWindowFeatureValues, recipe.hop_s, recipe.source.string()));
  }
  ws.features.assign(ws.rows() * ws.num_features, 0.0);

  FeaturePlan::Scratch scratch = plan.MakeScratch();
  std::vector<std::span<const double>> win(recipe.channel_names.size());
  for (std::size_t row = 0; row < ws.rows(); ++row) {
    for (std::size_t c = 0; c < win.size(); ++c) {
      win[c] = run.channels[c].empty()
                   ? std::span<const double>{}
                   : std::span<const double>(run.channels[c].data() + ws.start[row], ws.length[row]);
    }
    try {
      plan.Compute(win, std::span<double>(ws.features.data() + row * ws.num_features, ws.num_features), scratch);
    } catch (const std::runtime_error& e) {
      throw DataError(fmt::format("run {}: window at {:.3f} s: {}", run.info.name, run.Time(ws.start[row]), e.what()));
    }
  }
  return ws;
}

void AppendWindows(WindowSet& into, const WindowSet& part, std::uint32_t run_offset) {
  if (into.rows() == 0 && into.partition_label.empty()) {
    into.num_features = part.num_features;
  } else if (into.num_features != part.num_features) {
    throw std::invalid_argument(fmt::format("AppendWindows: windows with {} features cannot follow windows with {}",
                                            part.num_features, into.num_features));
  }
  const auto partition_offset = static_cast<std::uint32_t>(into.partition_label.size());
  into.features.insert(into.features.end(), part.features.begin(), part.features.end());
  into.label.insert(into.label.end(), part.label.begin(), part.label.end());
  for (const auto r : part.run) into.run.push_back(r + run_offset);
  for (const auto p : part.partition) into.partition.push_back(p + partition_offset);
  into.start.insert(into.start.end(), part.start.begin(), part.start.end());
  into.length.insert(into.length.end(), part.length.begin(), part.length.end());
  into.partition_label.insert(into.partition_label.end(), part.partition_label.begin(), part.partition_label.end());
  into.dropped_invalid += part.dropped_invalid;
  into.dropped_unlabelled += part.dropped_unlabelled;
  into.dropped_across += part.dropped_across;
  into.segmenter.segments += part.segmenter.segments;
  into.segmenter.warmup += part.segmenter.warmup;
  into.segmenter.too_short += part.segmenter.too_short;
  into.segmenter.too_long += part.segmenter.too_long;
  into.segmenter.truncated += part.segmenter.truncated;
}

WindowSet ExtractWindows(const Recipe& recipe, const FeaturePlan& plan, const std::vector<RunSignals>& runs,
                         std::size_t threads, const std::function<void(std::size_t, std::size_t)>& progress) {
  // Each run on its own (one scratch per run keeps the work free of shared state), then in run order.
  std::vector<WindowSet> parts(runs.size());
  eval::ParallelFor(
      runs.size(), threads, [&](std::size_t ri) { parts[ri] = ExtractRunWindows(recipe, plan, runs[ri]); }, progress);
  WindowSet ws;
  ws.num_features = plan.size();
  for (std::size_t ri = 0; ri < runs.size(); ++ri) {
    AppendWindows(ws, parts[ri], static_cast<std::uint32_t>(ri));
    parts[ri] = WindowSet{};  // free the part's copy
  }
  return ws;
}

WindowStreamer::WindowStreamer(const Recipe& recipe, const FeaturePlan& plan, std::uint32_t streams_present)
    : recipe_(recipe), plan_(plan), scratch_(plan.MakeScratch()) {
  auto segmenter = core::Segmenter::Make(recipe.segments.config);
  if (!segmenter) throw std::invalid_argument(segmenter.error().message);  // ParseRecipe checked it
  segmenter_ = *segmenter;
  capacity_ = std::size_t{segmenter_.max_length()} + segmenter_.max_lag();
  const std::size_t nc = recipe.channel_names.size();
  present_.resize(nc);
  window_.resize(nc);  // spans stay empty for missing channels
  ring_.resize(nc);
  linear_.resize(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    present_[c] = (recipe.channel_streams[c] & streams_present) == recipe.channel_streams[c];
    if (present_[c]) {
      ring_[c].assign(capacity_, 0.0);
      linear_[c].assign(capacity_, 0.0);
    }
  }
}

bool WindowStreamer::Step(std::span<const double> sample, bool valid, std::span<double> features_out) {
  for (std::size_t c = 0; c < ring_.size(); ++c) {
    if (present_[c]) ring_[c][head_] = sample[c];
  }
  head_ = (head_ + 1) % capacity_;
  const std::size_t k = k_++;
  const core::Segment seg = segmenter_.Step(sample[recipe_.segments.key]);
  const bool clean = validity_.Step(k, seg, valid);
  if (!seg) return false;
  if (!clean) {
    ++skipped_;
    return false;
  }
  for (std::size_t c = 0; c < ring_.size(); ++c) {
    if (!present_[c]) continue;
    // The segment's oldest sample sits seg.lag + seg.length places before head_ (the next sample's place).
    const auto& ring = ring_[c];
    auto& lin = linear_[c];
    std::size_t at = (head_ + capacity_ - seg.lag - seg.length) % capacity_;
    for (std::size_t i = 0; i < seg.length; ++i, at = at + 1 == capacity_ ? 0 : at + 1) lin[i] = ring[at];
    window_[c] = std::span<const double>(lin.data(), seg.length);
  }
  plan_.Compute(window_, features_out, scratch_);
  return true;
}

std::vector<std::size_t> FeaturePlan::VoteGroups(std::span<const std::size_t> columns, std::string_view vote_by) const {
  const bool by_channel = vote_by == "channel";
  std::vector<std::string> seen;
  std::vector<std::size_t> groups;
  for (const std::size_t c : columns) {
    const std::string& key = by_channel ? keys_[c].channel : keys_[c].descriptor;
    auto it = std::find(seen.begin(), seen.end(), key);
    if (it == seen.end()) it = seen.insert(seen.end(), key);
    groups.push_back(static_cast<std::size_t>(it - seen.begin()));
  }
  return groups;
}

void FeaturePlan::ResolveModelSpec(models::train::ModelSpec& spec, std::span<const std::size_t> columns) const {
  auto* vote = std::get_if<models::train::KnnVoteParams>(&spec);
  if (vote == nullptr || vote->vote_by == "given") return;
  vote->groups = VoteGroups(columns, vote->vote_by);
  const std::size_t g = vote->groups.empty() ? 0 : *std::max_element(vote->groups.begin(), vote->groups.end()) + 1;
  if (g > models::train::kMaxVoteGroups) {
    throw std::invalid_argument(fmt::format("model.vote_by = \"{}\": the features make {} groups, at most {} vote",
                                            vote->vote_by, g, models::train::kMaxVoteGroups));
  }
}

}  // namespace underfoot::pipelines
