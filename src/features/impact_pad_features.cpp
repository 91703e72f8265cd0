// Impact-pad pre-processing, joint segmentation and the 81 features (docs/impact_pad.md).
#include "underfoot/features/impact_pad_features.hpp"

#include <fmt/format.h>
#include <kissfft/kiss_fftr.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

#include "underfoot/features/window_descriptors.hpp"

namespace underfoot::features {
namespace {

constexpr std::size_t kHeelCells = core::kImpactPadCellsPerStrip;
constexpr std::array<const char*, 7> kCellStats = {"max", "min", "at_sum_peak", "mean", "var", "skew", "kurt"};
constexpr std::array<const char*, 6> kAccelStats = {"dzcr", "max", "min", "sum", "mean", "var"};
constexpr std::size_t kAcousticBands = 6;
constexpr std::size_t kCapacitiveBands = 9;

double Value(const core::Expected<double>& r, const char* what) {
  if (!r) throw std::invalid_argument(fmt::format("impact-pad features: {}: {}", what, r.error().message));
  return *r;
}

/// Population mean, variance, skewness and excess kurtosis of x (the shared descriptor library,
/// scipy.stats conventions; all 0 for fewer than 2 samples or a constant x).
struct Moments {
  double mean = 0, var = 0, skew = 0, kurt = 0, min = 0, max = 0;
};
Moments MomentsOf(std::span<const double> x) {
  Moments m;
  if (x.empty()) return m;
  if (x.size() < 2) {
    m.mean = m.min = m.max = x[0];
    return m;
  }
  static constexpr std::array<WindowStat, 6> kWhich = {WindowStat::kMean,     WindowStat::kHjorthActivity,
                                                       WindowStat::kSkewness, WindowStat::kKurtosis,
                                                       WindowStat::kMin,      WindowStat::kMax};
  std::array<double, 6> v{};
  const auto r = ComputeWindowStats<double>(x, kWhich, v);
  if (!r) throw std::invalid_argument(fmt::format("impact-pad features: moments: {}", r.error().message));
  m.mean = v[0];
  m.var = v[1];
  m.skew = v[2];
  m.kurt = v[3];
  m.min = v[4];
  m.max = v[5];
  return m;
}

double Zcr(std::span<const double> x) { return x.size() < 2 ? 0.0 : Value(ZeroCrossingRate<double>(x), "zcr"); }

/// Least-squares line through (t_i, x_i) of the rest samples, subtracted from every sample;
/// with fewer than two distinct rest times, their mean (or nothing) is subtracted.
void DetrendOnRest(std::span<const double> t, std::span<double> x, std::span<const char> rest) {
  double n = 0, st = 0, sx = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (rest[i] != 0) n += 1, st += t[i], sx += x[i];
  if (n == 0) return;
  const double tm = st / n, xm = sx / n;
  double stt = 0, stx = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (rest[i] != 0) stt += (t[i] - tm) * (t[i] - tm), stx += (t[i] - tm) * (x[i] - xm);
  const double slope = stt > 1e-12 ? stx / stt : 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) x[i] -= xm + slope * (t[i] - tm);
}

}  // namespace

std::array<std::string, kImpactPadFeatureCount> ImpactPadFeatureNames(const ImpactPadFeatureConfig& d) {
  std::array<std::string, kImpactPadFeatureCount> n;
  {
    std::size_t k = 0;
    for (std::size_t c = 0; c < kHeelCells; ++c)
      for (const char* s : kCellStats) n[k++] = fmt::format("tactile.heel{}.{}", c + 1, s);
    n[k++] = "tactile.sum.max";
    n[k++] = "tactile.sum.min";
    n[k++] = "tactile.sum.t80_s";
    n[k++] = "acoustic.zcr";
    for (std::size_t b = 0; b < kAcousticBands; ++b) {
      const double lo = d.acoustic_first_band_hz + static_cast<double>(b) * d.band_hop_hz;
      n[k++] = fmt::format("acoustic.band_{:.0f}_{:.0f}", lo, lo + d.band_width_hz);
    }
    for (const char* axis : {"x", "y", "z"})
      for (const char* s : kAccelStats) n[k++] = fmt::format("accel.{}.{}", axis, s);
    n[k++] = "cap.mean";
    n[k++] = "cap.var";
    for (std::size_t b = 0; b < kCapacitiveBands; ++b) {
      const double lo = static_cast<double>(b) * d.band_hop_hz;
      n[k++] = fmt::format("cap.band_{:.0f}_{:.0f}", lo, lo + d.band_width_hz);
    }
    if (k != kImpactPadFeatureCount) throw std::logic_error("impact-pad feature names: count");
  }
  return n;
}

const std::array<std::string, kImpactPadFeatureCount>& ImpactPadFeatureNames() {
  static const std::array<std::string, kImpactPadFeatureCount> names = ImpactPadFeatureNames(ImpactPadFeatureConfig{});
  return names;
}

ImpactSensor ImpactFeatureSensor(std::size_t feature) {
  for (std::size_t s = 0; s < kImpactSensorCount; ++s)
    if (feature < kImpactSensorFeatureBegin[s + 1]) return static_cast<ImpactSensor>(s);
  throw std::out_of_range(fmt::format("impact-pad feature index {} (there are {})", feature, kImpactPadFeatureCount));
}

void ValidateImpactPadFeatureConfig(const ImpactPadFeatureConfig& c) {
  const auto fail = [](const char* field, const std::string& why) {
    throw std::invalid_argument(fmt::format("impact-pad feature config: {}: {}", field, why));
  };
  const auto positive = [&](const char* field, double v) {
    if (!(v > 0) || !std::isfinite(v)) fail(field, fmt::format("must be a positive number, not {}", v));
  };
  positive("slow_rate_hz", c.slow_rate_hz);
  positive("fast_rate_hz", c.fast_rate_hz);
  if (c.fast_rate_hz <= c.slow_rate_hz) fail("fast_rate_hz", "must be above slow_rate_hz");
  positive("margin_s", c.margin_s);
  positive("on_score", c.on_score);
  positive("off_score", c.off_score);
  if (c.off_score > c.on_score) fail("off_score", "must not exceed on_score");
  if (c.off_frames < 1) fail("off_frames", "must be >= 1");
  positive("min_contact_s", c.min_contact_s);
  if (!(c.max_contact_s > c.min_contact_s)) fail("max_contact_s", "must exceed min_contact_s");
  if (c.rest_frames < 2) fail("rest_frames", "must be >= 2");
  if (!(c.rest_alpha > 0 && c.rest_alpha < 1)) fail("rest_alpha", "must be in (0, 1)");
  positive("tactile_noise_floor_kpa", c.tactile_noise_floor_kpa);
  positive("accel_noise_floor_g", c.accel_noise_floor_g);
  positive("acoustic_noise_floor", c.acoustic_noise_floor);
  positive("capacitive_noise_floor", c.capacitive_noise_floor);
  positive("acoustic_highpass_hz", c.acoustic_highpass_hz);
  if (c.acoustic_highpass_hz >= c.fast_rate_hz / 2) fail("acoustic_highpass_hz", "must be below the Nyquist frequency");
  if (c.nfft < 16 || c.nfft > (1U << 20) || (c.nfft & (c.nfft - 1)) != 0)
    fail("nfft", fmt::format("must be a power of two in 16..2^20, not {}", c.nfft));
  positive("band_width_hz", c.band_width_hz);
  positive("band_hop_hz", c.band_hop_hz);
  if (!(c.acoustic_first_band_hz >= 0)) fail("acoustic_first_band_hz", "must be >= 0");
  const double nyquist = c.fast_rate_hz / 2;
  const double acoustic_top = c.acoustic_first_band_hz + (kAcousticBands - 1) * c.band_hop_hz + c.band_width_hz;
  const double cap_top = (kCapacitiveBands - 1) * c.band_hop_hz + c.band_width_hz;
  if (acoustic_top > nyquist + 1e-9)
    fail("acoustic_first_band_hz", fmt::format("(with band_width_hz and band_hop_hz) the last acoustic band ends at "
                                               "{:.0f} Hz, above the Nyquist frequency {:.0f} Hz of "
                                               "fast_rate_hz {:.0f}",
                                               acoustic_top, nyquist, c.fast_rate_hz));
  if (cap_top > nyquist + 1e-9)
    fail("band_width_hz",
         fmt::format(
             "(with band_hop_hz) the last capacitive band ends at {:.0f} Hz, above the Nyquist frequency {:.0f} Hz",
             cap_top, nyquist));
  if (!(c.band_floor > 0)) fail("band_floor", "must be > 0");
  if (!(c.rise_fraction > 0 && c.rise_fraction <= 1)) fail("rise_fraction", "must be in (0, 1]");
}

// ---------------------------------------------------------------------------------------------
// Features of one segment

struct ImpactFeatureComputer::Impl {
  ImpactPadFeatureConfig config;
  kiss_fftr_cfg fft = nullptr;
  std::vector<float> fft_in;
  std::vector<kiss_fft_cpx> fft_out;
  std::vector<double> window;  // periodic Hann (scipy.signal.get_window("hann", nfft))
  double window_power = 0;     // sum w^2
  // Per-channel working copies of the segment.
  std::vector<double> slow_t, fast_t;
  std::array<std::vector<double>, kHeelCells> cells;
  std::array<std::vector<double>, 3> accel;
  std::vector<double> acoustic, capacitive, scratch;
  std::vector<char> slow_rest, fast_rest;  // 1 = outside the contact
  std::vector<double> psd, psd_noise;

  explicit Impl(const ImpactPadFeatureConfig& c) : config(c) {
    ValidateImpactPadFeatureConfig(c);
    fft = kiss_fftr_alloc(static_cast<int>(c.nfft), 0, nullptr, nullptr);
    if (fft == nullptr) throw std::runtime_error("impact-pad features: KissFFT could not allocate its plan");
    fft_in.resize(c.nfft);
    fft_out.resize(c.nfft / 2 + 1);
    window.resize(c.nfft);
    for (std::size_t i = 0; i < c.nfft; ++i) {
      window[i] = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(c.nfft));
      window_power += window[i] * window[i];
    }
  }
  ~Impl() { kiss_fftr_free(fft); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  /// Welch power spectral density (scipy.signal.welch: Hann window of nfft, 50 % overlap, no
  /// detrending, one-sided density in units^2/Hz) of x, accumulated into `out` with weight = the
  /// number of segments; returns that number. A piece shorter than nfft is one zero-padded segment
  /// under a Hann window of its own length.
  std::size_t WelchAccumulate(std::span<const double> x, std::vector<double>& out) {
    const std::size_t nfft = config.nfft, bins = nfft / 2 + 1;
    out.resize(bins, 0.0);
    if (x.size() < 2) return 0;
    std::size_t segments = 0;
    const auto one = [&](std::size_t begin, std::size_t len, bool own_window) {
      double wp = window_power;
      if (own_window) {
        wp = 0;
        for (std::size_t i = 0; i < len; ++i) {
          const double w =
              0.5 - 0.5 * std::cos(2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(len));
          fft_in[i] = static_cast<float>(w * x[begin + i]);
          wp += w * w;
        }
        std::fill(fft_in.begin() + static_cast<std::ptrdiff_t>(len), fft_in.end(), 0.0F);
      } else {
        for (std::size_t i = 0; i < nfft; ++i) fft_in[i] = static_cast<float>(window[i] * x[begin + i]);
      }
      if (wp <= 0) return;
      kiss_fftr(fft, fft_in.data(), fft_out.data());
      const double scale = 1.0 / (config.fast_rate_hz * wp);
      for (std::size_t k = 0; k < bins; ++k) {
        const double re = fft_out[k].r, im = fft_out[k].i;
        const double one_sided = (k == 0 || k == bins - 1) ? 1.0 : 2.0;
        out[k] += one_sided * scale * (re * re + im * im);
      }
      ++segments;
    };
    if (x.size() < nfft) {
      one(0, x.size(), true);
    } else {
      const std::size_t hop = nfft / 2;
      for (std::size_t b = 0; b + nfft <= x.size(); b += hop) one(b, nfft, false);
    }
    return segments;
  }

  /// Energy in [lo, hi) Hz of a one-sided density: sum of the bins whose frequency lies there,
  /// times the bin width, as log10(energy + floor).
  double BandLog(const std::vector<double>& p, double lo, double hi) const {
    const double df = config.fast_rate_hz / static_cast<double>(config.nfft);
    double e = 0;
    const double nyquist = config.fast_rate_hz / 2;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const double f = static_cast<double>(k) * df;
      // [lo, hi); a band reaching the Nyquist frequency keeps its last bin (as window_descriptors.hpp).
      if (f >= lo && (f < hi || (k + 1 == p.size() && hi >= nyquist))) e += p[k] * df;
    }
    return std::log10(e + config.band_floor);
  }

  void Load(const ImpactSegmentView& s) {
    const std::size_t ns = s.slow.size(), nf = s.fast.size();
    // Contact: the slow frames from the onset frame to the offset frame (compared with half a frame
    // of slack, since frame times are phase + n / rate and offset + 1 / rate can round either way)
    // and the fast frames from the onset to the end of the offset frame's interval.
    const double half_frame = 0.5 / config.slow_rate_hz;
    const double contact_end = s.offset_s + 1.0 / config.slow_rate_hz;
    slow_t.resize(ns);
    slow_rest.resize(ns);
    for (auto& c : cells) c.resize(ns);
    for (auto& a : accel) a.resize(ns);
    for (std::size_t i = 0; i < ns; ++i) {
      const auto& f = s.slow[i];
      slow_t[i] = f.time_s;
      slow_rest[i] = static_cast<char>(f.time_s < s.onset_s - half_frame || f.time_s > s.offset_s + half_frame);
      for (std::size_t c = 0; c < kHeelCells; ++c) cells[c][i] = f.tactile_kpa[core::kImpactPadHeelFirstCell + c];
      for (std::size_t a = 0; a < 3; ++a) accel[a][i] = f.accel_g[a];
    }
    fast_t.resize(nf);
    fast_rest.resize(nf);
    acoustic.resize(nf);
    capacitive.resize(nf);
    for (std::size_t i = 0; i < nf; ++i) {
      fast_t[i] = s.fast[i].time_s;
      fast_rest[i] = static_cast<char>(s.fast[i].time_s < s.onset_s || s.fast[i].time_s >= contact_end);
      acoustic[i] = s.fast[i].acoustic;
      capacitive[i] = s.fast[i].capacitive;
    }
  }

  void Corrupt(ImpactSensor sensor, SensorCorruption corruption, std::uint64_t seed) {
    if (corruption == SensorCorruption::kNone) return;
    std::mt19937_64 rng(seed);
    const auto apply = [&](std::vector<double>& x) {
      if (corruption == SensorCorruption::kZeros) {
        std::fill(x.begin(), x.end(), 0.0);
        return;
      }
      const auto m = MomentsOf(x);
      std::normal_distribution<double> noise(0.0, std::sqrt(m.var));
      for (auto& v : x) v = m.var > 0 ? noise(rng) : 0.0;
    };
    switch (sensor) {
      case ImpactSensor::kTactile:
        for (auto& c : cells) apply(c);
        break;
      case ImpactSensor::kAcoustic:
        apply(acoustic);
        break;
      case ImpactSensor::kAccelerometer:
        for (auto& a : accel) apply(a);
        break;
      case ImpactSensor::kCapacitive:
        apply(capacitive);
        break;
    }
  }

  /// Tactile block (45): heel cells detrended on the rest frames (zero drift); per cell max, min,
  /// the value when the heel sum peaks, mean, variance, skewness, kurtosis; then the sum's max,
  /// min and the time from the contact onset to its first reaching rise_fraction of its max (0 if
  /// the max is not positive or lies before the onset).
  void Tactile(double onset_s, std::span<double> out) {
    const std::size_t n = slow_t.size();
    for (auto& c : cells) DetrendOnRest(slow_t, c, slow_rest);
    scratch.assign(n, 0.0);
    for (const auto& c : cells)
      for (std::size_t i = 0; i < n; ++i) scratch[i] += c[i];
    std::size_t peak = 0;
    for (std::size_t i = 1; i < n; ++i)
      if (scratch[i] > scratch[peak]) peak = i;
    std::size_t k = 0;
    for (const auto& c : cells) {
      const auto m = MomentsOf(c);
      out[k++] = m.max;
      out[k++] = m.min;
      out[k++] = n > 0 ? c[peak] : 0.0;
      out[k++] = m.mean;
      out[k++] = m.var;
      out[k++] = m.skew;
      out[k++] = m.kurt;
    }
    const auto sm = MomentsOf(scratch);
    out[k++] = sm.max;
    out[k++] = sm.min;
    double t80 = 0;
    if (n > 0 && sm.max > 0) {
      for (std::size_t i = 0; i < n; ++i)
        if (slow_t[i] >= onset_s && scratch[i] >= config.rise_fraction * sm.max) {
          t80 = slow_t[i] - onset_s;
          break;
        }
    }
    out[k++] = t80;
  }

  /// Acoustic block (7): 2nd-order Butterworth high-pass (RBJ cookbook biquad, Q = 1/sqrt 2) over
  /// the whole segment; zero-crossing rate of the contact part; Welch PSD of the contact part
  /// minus that of the rest part (spectral subtraction, Boll 1979, clamped at 0); six band energies.
  void Acoustic(std::span<double> out) {
    const double w0 = 2 * std::numbers::pi * config.acoustic_highpass_hz / config.fast_rate_hz;
    const double alpha = std::sin(w0) / std::numbers::sqrt2;  // sin(w0) / (2 Q), Q = 1/sqrt(2)
    const double cw = std::cos(w0), a0 = 1 + alpha;
    const double b0 = (1 + cw) / 2 / a0, b1 = -(1 + cw) / a0, b2 = (1 + cw) / 2 / a0, a1 = -2 * cw / a0,
                 a2 = (1 - alpha) / a0;
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (auto& v : acoustic) {
      const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1, x1 = v, y2 = y1, y1 = y;
      v = y;
    }
    Spectra(acoustic);
    scratch.clear();
    for (std::size_t i = 0; i < acoustic.size(); ++i)
      if (fast_rest[i] == 0) scratch.push_back(acoustic[i]);
    out[0] = Zcr(scratch);
    for (std::size_t k = 0; k < psd.size(); ++k) psd[k] = std::max(0.0, psd[k] - psd_noise[k]);
    for (std::size_t b = 0; b < kAcousticBands; ++b) {
      const double lo = config.acoustic_first_band_hz + static_cast<double>(b) * config.band_hop_hz;
      out[1 + b] = BandLog(psd, lo, lo + config.band_width_hz);
    }
  }

  /// psd = Welch PSD of the contact run of x, psd_noise = of the rest runs (each contiguous run
  /// separately, averaged over all their segments).
  void Spectra(const std::vector<double>& x) {
    psd.assign(config.nfft / 2 + 1, 0.0);
    psd_noise.assign(config.nfft / 2 + 1, 0.0);
    std::size_t n_contact = 0, n_rest = 0;
    std::size_t i = 0;
    while (i < x.size()) {
      std::size_t j = i;
      while (j < x.size() && fast_rest[j] == fast_rest[i]) ++j;
      const std::span<const double> piece(x.data() + i, j - i);
      if (fast_rest[i] != 0)
        n_rest += WelchAccumulate(piece, psd_noise);
      else
        n_contact += WelchAccumulate(piece, psd);
      i = j;
    }
    if (n_contact > 0)
      for (auto& p : psd) p /= static_cast<double>(n_contact);
    if (n_rest > 0)
      for (auto& p : psd_noise) p /= static_cast<double>(n_rest);
  }

  /// Accelerometer block (18): each axis zero-aligned (minus its mean over the rest frames before
  /// the onset); per axis the zero-crossing rate of the first difference dx (the descriptor
  /// library's zcr, i.e. sign changes of dx - mean(dx)), max, min, sum, mean, variance over the
  /// segment.
  void Accelerometer(std::span<double> out) {
    std::size_t k = 0;
    for (auto& a : accel) {
      ZeroAlignBeforeOnset(a, slow_rest);
      scratch.resize(a.size() > 0 ? a.size() - 1 : 0);
      for (std::size_t i = 0; i + 1 < a.size(); ++i) scratch[i] = a[i + 1] - a[i];
      out[k++] = Zcr(scratch);
      const auto m = MomentsOf(a);
      double sum = 0;
      for (const double v : a) sum += v;
      out[k++] = m.max;
      out[k++] = m.min;
      out[k++] = sum;
      out[k++] = m.mean;
      out[k++] = m.var;
    }
  }

  /// Capacitive block (11): zero-aligned like the accelerometer; mean and variance of the contact
  /// part; nine band energies of its Welch PSD.
  void Capacitive(std::span<double> out) {
    ZeroAlignBeforeOnset(capacitive, fast_rest);
    Spectra(capacitive);
    scratch.clear();
    for (std::size_t i = 0; i < capacitive.size(); ++i)
      if (fast_rest[i] == 0) scratch.push_back(capacitive[i]);
    const auto m = MomentsOf(scratch);
    out[0] = m.mean;
    out[1] = m.var;
    for (std::size_t b = 0; b < kCapacitiveBands; ++b) {
      const double lo = static_cast<double>(b) * config.band_hop_hz;
      out[2 + b] = BandLog(psd, lo, lo + config.band_width_hz);
    }
  }

  static void ZeroAlignBeforeOnset(std::vector<double>& x, const std::vector<char>& rest) {
    double s = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < x.size() && rest[i] != 0; ++i) s += x[i], ++n;
    if (n == 0) return;
    const double m = s / static_cast<double>(n);
    for (auto& v : x) v -= m;
  }

  void ComputeBlocks(const ImpactSegmentView& s, std::optional<ImpactSensor> only,
                     std::span<double, kImpactPadFeatureCount> out) {
    const auto block = [&](ImpactSensor sensor) {
      const auto b = kImpactSensorFeatureBegin[static_cast<std::size_t>(sensor)];
      return std::span<double>(out.data() + b, kImpactSensorFeatureBegin[static_cast<std::size_t>(sensor) + 1] - b);
    };
    const auto want = [&](ImpactSensor sensor) { return !only || *only == sensor; };
    if (want(ImpactSensor::kTactile)) Tactile(s.onset_s, block(ImpactSensor::kTactile));
    if (want(ImpactSensor::kAcoustic)) Acoustic(block(ImpactSensor::kAcoustic));
    if (want(ImpactSensor::kAccelerometer)) Accelerometer(block(ImpactSensor::kAccelerometer));
    if (want(ImpactSensor::kCapacitive)) Capacitive(block(ImpactSensor::kCapacitive));
    for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k)
      if (want(ImpactFeatureSensor(k)) && !std::isfinite(out[k]))
        throw std::invalid_argument(fmt::format("impact-pad features: {} is not finite for the segment {:.3f}-{:.3f} s",
                                                ImpactPadFeatureNames()[k], s.start_s, s.end_s));
  }
};

ImpactFeatureComputer::ImpactFeatureComputer(const ImpactPadFeatureConfig& config)
    : impl_(std::make_unique<Impl>(config)) {}
ImpactFeatureComputer::~ImpactFeatureComputer() = default;

void ImpactFeatureComputer::Compute(const ImpactSegmentView& segment, std::span<double, kImpactPadFeatureCount> out) {
  impl_->Load(segment);
  impl_->ComputeBlocks(segment, std::nullopt, out);
}

void ImpactFeatureComputer::ComputeCorrupted(const ImpactSegmentView& segment, ImpactSensor sensor,
                                             SensorCorruption corruption, std::uint64_t noise_seed,
                                             std::span<double, kImpactPadFeatureCount> out) {
  impl_->Load(segment);
  impl_->Corrupt(sensor, corruption, noise_seed);
  impl_->ComputeBlocks(segment, sensor, out);
}

}  // namespace underfoot::features
