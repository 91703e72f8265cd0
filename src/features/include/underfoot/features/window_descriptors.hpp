#pragma once
/// Descriptors of one channel window x[0..n), shared by every pipeline (recipe-driven IMU and wheel
/// windows, acoustic windows, skin vibration) on the host (T = double) and the microcontroller
/// (T = float). Heap-free, no exceptions, no RTTI: spans in, values out, caller-owned scratch.
///
/// Definitions (docs/descriptors.md has the table with references and edge cases):
///   mean = 1/n sum x_i                        std  = sqrt(m2)     (population, ddof = 0, np.std)
///   min, max                                   rms  = sqrt(1/n sum x_i^2)
///   mav  = 1/n sum |x_i|                       wl   = sum_{i>=1} |x_i - x_{i-1}|  (Hudgins 1993)
///   m_k  = 1/n sum (x_i - mean)^k              (central moments, two-pass, see below)
///   skewness = m3 / m2^1.5                     (scipy.stats.skew, bias=True)
///   kurtosis = m4 / m2^2 - 3                   (scipy.stats.kurtosis, fisher=True, bias=True)
///   zcr  = #{i in 1..n-1 : (x_i - mean)(x_{i-1} - mean) < 0} / (n - 1)
///   Hjorth (Hjorth 1970), dx = np.diff(x):  activity = var(x), mobility = sqrt(var(dx) / var(x)),
///                                            complexity = mobility(dx) / mobility(x)
///   spectral_centroid = sum f_k P_k / sum P_k over the one-sided power spectrum P (below)
///   Pearson correlation of two windows (np.corrcoef)
///
/// Edge cases: a constant window (min == max) has mean = x_0 exactly and std, skewness, kurtosis,
/// zcr, all Hjorth values, spectral power and centroid all 0 (scipy would give NaN for the shape
/// statistics; we never emit NaN). Any other zero variance (var(x), var(dx) exactly 0) makes the
/// ratio that divides by it 0. Every result is finite or the call returns a core::Error.
///
/// Refusal: a window is refused ("x must be finite ...") when a sample is NaN or infinite or when
/// the serial sum x_i or sum x_i^2 overflows T, whatever is asked: |x| > 1.3e154 in double is
/// refused even for min alone (detail::PassesFiniteRule proves or decides it for every plan), so a
/// window has one fate whatever descriptors a recipe names.
///
/// Plans: ComputeWindowStats computes only the sums the requested statistics need
/// (detail::PlanWindowStats), each by the same operations in the same order as the full set, so a
/// statistic has the same bits alone, in any subset and in the full set.
///
/// Numerics: moments are computed in T by the corrected two-pass algorithm (Chan, Golub, LeVeque
/// 1983, "Algorithms for computing the sample variance", eq. 1.7, extended to m3 and m4): the mean
/// first, then sums of centred powers, and the residual mean of the centred values removed exactly
/// by the shift identities of central moments. No raw power sums, so an accelerometer axis at
/// 9.8 m/s^2 with millimetre-per-second^2 vibration keeps its digits.
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>

#include "underfoot/core/expected.hpp"

namespace underfoot::features {

// ---------------------------------------------------------------------------------------------
// Names

/// The descriptors a recipe can name. The order is that of kWindowStatNames.
enum class WindowStat : std::uint8_t {
  kMean = 0,
  kStd,
  kMin,
  kMax,
  kRms,
  kMav,
  kWaveformLength,
  kSkewness,
  kKurtosis,
  kZeroCrossingRate,
  kHjorthActivity,
  kHjorthMobility,
  kHjorthComplexity,
  kSpectralCentroid,
};

inline constexpr std::size_t kNumWindowStats = 14;

/// Names used in recipe files, fixtures and tables, indexed by WindowStat.
inline constexpr std::array<std::string_view, kNumWindowStats> kWindowStatNames = {"mean",
                                                                                   "std",
                                                                                   "min",
                                                                                   "max",
                                                                                   "rms",
                                                                                   "mav",
                                                                                   "wl",
                                                                                   "skewness",
                                                                                   "kurtosis",
                                                                                   "zcr",
                                                                                   "hjorth_activity",
                                                                                   "hjorth_mobility",
                                                                                   "hjorth_complexity",
                                                                                   "spectral_centroid"};

/// Every WindowStat, in enum order.
inline constexpr std::array<WindowStat, kNumWindowStats> kAllWindowStats = {WindowStat::kMean,
                                                                            WindowStat::kStd,
                                                                            WindowStat::kMin,
                                                                            WindowStat::kMax,
                                                                            WindowStat::kRms,
                                                                            WindowStat::kMav,
                                                                            WindowStat::kWaveformLength,
                                                                            WindowStat::kSkewness,
                                                                            WindowStat::kKurtosis,
                                                                            WindowStat::kZeroCrossingRate,
                                                                            WindowStat::kHjorthActivity,
                                                                            WindowStat::kHjorthMobility,
                                                                            WindowStat::kHjorthComplexity,
                                                                            WindowStat::kSpectralCentroid};

/// The recipe name of `s` ("?" for a value outside the enum).
constexpr std::string_view WindowStatName(WindowStat s) {
  const auto i = static_cast<std::size_t>(s);
  return i < kNumWindowStats ? kWindowStatNames[i] : std::string_view("?");
}

/// The WindowStat called `name` (exact, case-sensitive match), or nullopt.
constexpr std::optional<WindowStat> ParseWindowStat(std::string_view name) {
  for (std::size_t i = 0; i < kNumWindowStats; ++i) {
    if (kWindowStatNames[i] == name) return static_cast<WindowStat>(i);
  }
  return std::nullopt;
}

/// Fewest samples a stat is defined for: 2 for those built on a first difference (wl, zcr,
/// hjorth_mobility), 3 for hjorth_complexity (second difference), 1 otherwise.
constexpr std::size_t WindowStatMinSamples(WindowStat s) {
  switch (s) {
    case WindowStat::kWaveformLength:
    case WindowStat::kZeroCrossingRate:
    case WindowStat::kHjorthMobility:
      return 2;
    case WindowStat::kHjorthComplexity:
      return 3;
    default:
      return 1;
  }
}

// ---------------------------------------------------------------------------------------------
// Spectral configuration and FFT

/// A complex value of the FFT scratch (plain aggregate: no std::complex, whose multiplication
/// calls a NaN-recovering library routine).
template <class T>
struct Complex {
  T re;
  T im;
};

/// Taper applied to the mean-removed window before the FFT.
enum class SpectralWindow : std::uint8_t {
  kRectangular = 0,
  /// Periodic Hann, w_i = 0.5 - 0.5 cos(2 pi i / n), i = 0..n-1: scipy.signal.get_window("hann", n)
  /// (fftbins=True), the window scipy.signal.periodogram uses for window="hann".
  kHann = 1,
};

/// How a window becomes a power spectrum. The window is mean-removed (scipy.signal.periodogram
/// detrend="constant"), multiplied by `window`, zero-padded to nfft, and
///   P_k = |X_k|^2 / n,  X_k = sum_{i<n} x'_i exp(-2 pi i k i / nfft),  k = 0..nfft/2,
///   f_k = k * fs / nfft  (computed as (k * fs) / nfft).
/// P is not scaled as a density (no 1/fs, no doubling of the inner bins, no 1/sum(w^2)): band
/// energies are in (signal unit)^2, comparable between windows of one recipe, and the centroid does
/// not depend on the scale.
struct SpectralConfig {
  /// Sampling rate fs in Hz; finite and > 0.
  double sample_rate_hz = 0.0;
  /// FFT length: a power of two >= max(n, 2). 0 picks the smallest such power of two.
  std::size_t nfft = 0;
  SpectralWindow window = SpectralWindow::kRectangular;
};

/// A frequency band [lo_hz, hi_hz) with 0 <= lo_hz < hi_hz <= fs/2. Bin k belongs to it when
/// lo_hz <= f_k < hi_hz; a band whose hi_hz equals fs/2 also includes the Nyquist bin f = fs/2, so
/// bands that tile [0, fs/2] count every bin exactly once.
struct FrequencyBand {
  double lo_hz = 0.0;
  double hi_hz = 0.0;
};

constexpr bool IsPowerOfTwo(std::size_t n) { return n != 0 && (n & (n - 1)) == 0; }

/// The smallest power of two >= n (1 for n = 0).
constexpr std::size_t NextPowerOfTwo(std::size_t n) {
  std::size_t p = 1;
  while (p < n) p <<= 1;
  return p;
}

/// The FFT length SpectralConfig{.nfft = nfft} means for an n-sample window (0 picks the smallest
/// power of two >= max(n, 2)); the result is not validated.
constexpr std::size_t ResolveNfft(std::size_t nfft, std::size_t n) {
  return nfft != 0 ? nfft : NextPowerOfTwo(n < 2 ? 2 : n);
}

/// Complex values of scratch the spectral functions need for an FFT length nfft: nfft/2 for the
/// half-length complex FFT of the real-input algorithm plus nfft/2 twiddle factors.
constexpr std::size_t SpectralScratchSize(std::size_t nfft) { return nfft; }

/// Bins of the one-sided spectrum: nfft/2 + 1.
constexpr std::size_t NumSpectrumBins(std::size_t nfft) { return nfft / 2 + 1; }

/// Scratch of the spectral descriptors that remembers what it holds, so that several spectral
/// descriptors of one window (spectral_centroid and band energies, say) pay for one FFT, and each
/// FFT length computes its twiddle factors once. Reuse changes no bit: the numbers reused are the
/// very ones a fresh computation would produce. `data` holds at least SpectralScratchSize(nfft)
/// complex values and belongs to this object while it is used.
///
/// The remembered spectrum is keyed by the samples' address and length, the FFT length and the
/// taper, not by their values: call ForgetSpectrum() before the samples at that address change
/// (each new window). The twiddles stay valid for as long as `data` is only written through here.
template <class T>
struct SpectralScratch {
  explicit SpectralScratch(std::span<Complex<T>> storage) : data(storage) {}
  void ForgetSpectrum() { spectrum_of = nullptr; }

  std::span<Complex<T>> data;
  std::size_t twiddles_nfft = 0;   // data[nfft/2, nfft) holds exp(-2 pi i k / nfft); 0: nothing
  const T* spectrum_of = nullptr;  // data[0, nfft/2) holds the power spectrum of these samples
  std::size_t spectrum_n = 0;
  std::size_t spectrum_nfft = 0;
  SpectralWindow spectrum_window = SpectralWindow::kRectangular;
};

namespace detail {

/// tw[k] = exp(-2 pi i k / nfft) for k in [0, nfft/2). Only the first octant calls cos/sin; the
/// rest follows from exp(-i(pi/2 - t)) = (sin t, -cos t) and exp(-i(pi/2 + t)) = -i exp(-i t).
template <class T>
void FillTwiddles(Complex<T>* tw, std::size_t nfft) {
  const T two_pi = static_cast<T>(2) * std::numbers::pi_v<T>;
  const auto angle = [&](std::size_t k) { return (two_pi * static_cast<T>(k)) / static_cast<T>(nfft); };
  if (nfft < 8) {
    for (std::size_t k = 0; k < nfft / 2; ++k) tw[k] = {std::cos(angle(k)), -std::sin(angle(k))};
    return;
  }
  const std::size_t quarter = nfft / 4;
  const std::size_t eighth = nfft / 8;
  for (std::size_t k = 0; k < eighth; ++k) {
    const T c = std::cos(angle(k));
    const T s = std::sin(angle(k));
    tw[k] = {c, -s};
    tw[quarter - k] = {s, -c};
  }
  tw[eighth] = {std::cos(angle(eighth)), -std::sin(angle(eighth))};
  for (std::size_t j = 0; j < quarter; ++j) tw[quarter + j] = {tw[j].im, -tw[j].re};
}

/// In-place iterative radix-2 decimation-in-time FFT of z[0..m), m a power of two: bit-reversal
/// permutation, then log2(m) butterfly stages. `tw` holds exp(-2 pi i k / (m * stride)), so the
/// stage of span len uses tw[j * stride * m / len] = exp(-2 pi i j / len).
template <class T>
void FftInPlace(Complex<T>* z, std::size_t m, const Complex<T>* tw, std::size_t stride) {
  if (m < 2) return;
  for (std::size_t i = 1, j = 0; i < m; ++i) {
    std::size_t bit = m >> 1;
    for (; (j & bit) != 0; bit >>= 1) j ^= bit;
    j |= bit;
    if (i < j) std::swap(z[i], z[j]);
  }
  // Span 2: the twiddle is 1.
  for (std::size_t s = 0; s < m; s += 2) {
    const Complex<T> a = z[s];
    const Complex<T> b = z[s + 1];
    z[s] = {a.re + b.re, a.im + b.im};
    z[s + 1] = {a.re - b.re, a.im - b.im};
  }
  for (std::size_t len = 4; len <= m; len <<= 1) {
    const std::size_t half = len >> 1;
    const std::size_t step = stride * (m / len);
    for (std::size_t s = 0; s < m; s += len) {
      Complex<T>* lo = z + s;
      Complex<T>* hi = lo + half;
      for (std::size_t j = 0; j < half; ++j) {
        const Complex<T> w = tw[j * step];
        const Complex<T> b = hi[j];
        const T br = b.re * w.re - b.im * w.im;
        const T bi = b.re * w.im + b.im * w.re;
        const Complex<T> a = lo[j];
        lo[j] = {a.re + br, a.im + bi};
        hi[j] = {a.re - br, a.im - bi};
      }
    }
  }
}

template <class T>
struct ValidSpectral {
  std::size_t nfft;
  T fs;
};

/// Checks a SpectralConfig and the scratch for an n-sample window.
template <class T>
core::Expected<ValidSpectral<T>> ValidateSpectral(std::size_t n, const SpectralConfig& c, std::size_t scratch_size) {
  if (!(std::isfinite(c.sample_rate_hz) && c.sample_rate_hz > 0.0)) {
    return core::Error{"SpectralConfig.sample_rate_hz must be finite and > 0"};
  }
  const std::size_t nfft = ResolveNfft(c.nfft, n);
  if (!IsPowerOfTwo(nfft) || nfft < n || nfft < 2) {
    return core::Error{"SpectralConfig.nfft must be a power of two >= max(window length, 2)"};
  }
  if (c.window != SpectralWindow::kRectangular && c.window != SpectralWindow::kHann) {
    return core::Error{"SpectralConfig.window is not a SpectralWindow"};
  }
  if (scratch_size < SpectralScratchSize(nfft)) {
    return core::Error{"scratch must hold SpectralScratchSize(nfft) complex values"};
  }
  return ValidSpectral<T>{nfft, static_cast<T>(c.sample_rate_hz)};
}

/// The one-sided power spectrum of the window (mean `mean` removed, tapered, zero-padded to nfft)
/// written into scratch: P_k in scratch[k].re for k < nfft/2, P_{nfft/2} in scratch[0].im.
///
/// Real-input FFT through one complex FFT of half length M = nfft/2: z_m = x'_{2m} + i x'_{2m+1},
/// Z = FFT_M(z), then with E_k = (Z_k + conj Z_{M-k}) / 2, O_k = (Z_k - conj Z_{M-k}) / (2i):
/// X_k = E_k + W^k O_k and X_{M-k} = conj(E_k - W^k O_k), W = exp(-2 pi i / nfft).
/// The twiddles at scratch + nfft/2 are filled unless `twiddles_ready` says they already hold them.
template <class T>
void PowerSpectrumIntoScratch(std::span<const T> x, T mean, SpectralWindow window, std::size_t nfft,
                              Complex<T>* scratch, bool twiddles_ready = false) {
  const std::size_t n = x.size();
  const std::size_t m = nfft / 2;
  Complex<T>* z = scratch;
  Complex<T>* tw = scratch + m;
  if (!twiddles_ready) FillTwiddles(tw, nfft);

  // Pack the centred, zero-padded window two real samples per complex value, then taper it.
  const std::size_t pairs = n / 2;
  for (std::size_t k = 0; k < pairs; ++k) z[k] = {x[2 * k] - mean, x[2 * k + 1] - mean};
  std::size_t next = pairs;
  if (n % 2 != 0) z[next++] = {x[n - 1] - mean, T(0)};
  for (; next < m; ++next) z[next] = {T(0), T(0)};
  if (window == SpectralWindow::kHann) {
    // w_i = w_{n-i}: one cosine per pair of samples. Sample i sits in z[i / 2], re or im.
    const auto sample = [z](std::size_t i) -> T& { return (i & 1) != 0 ? z[i >> 1].im : z[i >> 1].re; };
    const T two_pi = static_cast<T>(2) * std::numbers::pi_v<T>;
    z[0].re = T(0);
    for (std::size_t i = 1; 2 * i <= n; ++i) {
      const T w = T(0.5) - T(0.5) * std::cos((two_pi * static_cast<T>(i)) / static_cast<T>(n));
      sample(i) *= w;
      if (n - i != i) sample(n - i) *= w;
    }
  }

  FftInPlace(z, m, tw, 2);

  // Unpack. 2 X_k = (a + b) + W^k (d.im, -d.re) with a = Z_k, b = conj Z_{M-k}, d = a - b;
  // P = |2 X|^2 / (4 n).
  const T inv_n = T(1) / static_cast<T>(n);
  const T inv_4n = T(1) / (T(4) * static_cast<T>(n));
  const Complex<T> z0 = z[0];
  const T x0 = z0.re + z0.im;
  const T xm = z0.re - z0.im;
  for (std::size_t k = 1; k < m - k; ++k) {
    const Complex<T> a = z[k];
    const Complex<T> b = {z[m - k].re, -z[m - k].im};
    const T er = a.re + b.re;
    const T ei = a.im + b.im;
    const T orr = a.im - b.im;  // 2 O_k = (d.im, -d.re)
    const T oi = b.re - a.re;
    const Complex<T> w = tw[k];
    const T wor = orr * w.re - oi * w.im;
    const T woi = orr * w.im + oi * w.re;
    const T pr = er + wor, pim = ei + woi;  // 2 X_k
    const T qr = er - wor, qi = ei - woi;   // 2 conj X_{M-k}
    z[k].re = (pr * pr + pim * pim) * inv_4n;
    z[m - k].re = (qr * qr + qi * qi) * inv_4n;
  }
  if (m >= 2) {  // k = M/2: X = conj Z_{M/2}
    const Complex<T> c = z[m / 2];
    z[m / 2].re = (c.re * c.re + c.im * c.im) * inv_n;
  }
  z[0].re = x0 * x0 * inv_n;
  z[0].im = xm * xm * inv_n;
}

/// The power spectrum of x (mean `mean` removed) in s.data, computed unless s already holds it;
/// returns s.data.data() in PowerSpectrumIntoScratch's layout.
template <class T>
const Complex<T>* SpectrumOf(std::span<const T> x, T mean, SpectralWindow window, std::size_t nfft,
                             SpectralScratch<T>& s) {
  if (s.spectrum_of == x.data() && s.spectrum_n == x.size() && s.spectrum_nfft == nfft && s.spectrum_window == window) {
    return s.data.data();
  }
  PowerSpectrumIntoScratch(x, mean, window, nfft, s.data.data(), s.twiddles_nfft == nfft);
  s.twiddles_nfft = nfft;
  s.spectrum_of = x.data();
  s.spectrum_n = x.size();
  s.spectrum_nfft = nfft;
  s.spectrum_window = window;
  return s.data.data();
}

template <class T>
T PowerAt(const Complex<T>* scratch, std::size_t k, std::size_t nfft) {
  return k == nfft / 2 ? scratch[0].im : scratch[k].re;
}

template <class T>
T BinFrequency(std::size_t k, T fs, std::size_t nfft) {
  return (static_cast<T>(k) * fs) / static_cast<T>(nfft);
}

template <class T>
T CentroidFromScratch(const Complex<T>* scratch, std::size_t nfft, T fs) {
  T weighted = 0;
  T total = 0;
  for (std::size_t k = 0; k <= nfft / 2; ++k) {
    const T p = PowerAt(scratch, k, nfft);
    weighted += BinFrequency(k, fs, nfft) * p;
    total += p;
  }
  return total > T(0) ? weighted / total : T(0);
}

// ---- moments

template <class T>
struct FirstPass {
  T sum = 0, sum_sq = 0, sum_abs = 0, wl = 0, min = 0, max = 0;
  bool nan = false;  // a NaN or infinite sample was seen (kept by FirstPassPlan::kMinMax only)
};

/// The accumulators a first pass keeps: the plan of a set of statistics (PlanWindowStats). Every
/// accumulator a plan keeps is computed by the very operations, in the very order, of kAll, so a
/// statistic has the same bits under every plan that computes it.
enum class FirstPassPlan : std::uint8_t {
  kAll = 0,  // sum, sum_sq, sum_abs, wl, min, max
  kMoments,  // sum, min, max: mean, and the mean the centred statistics and spectra remove
  kMinMax,   // min, max and a non-finite flag: min, max
  kSumSq,    // sum_sq: rms
  kSumAbs,   // sum_abs: mav
  kWl,       // wl, min, max: waveform length (min and max bound the sum of squares)
};

template <FirstPassPlan kPlan>
struct FirstPassParts {
  static constexpr bool kSum = kPlan == FirstPassPlan::kAll || kPlan == FirstPassPlan::kMoments;
  static constexpr bool kSumSq = kPlan == FirstPassPlan::kAll || kPlan == FirstPassPlan::kSumSq;
  static constexpr bool kSumAbs = kPlan == FirstPassPlan::kAll || kPlan == FirstPassPlan::kSumAbs;
  static constexpr bool kWl = kPlan == FirstPassPlan::kAll || kPlan == FirstPassPlan::kWl;
  static constexpr bool kExtrema = kPlan != FirstPassPlan::kSumSq && kPlan != FirstPassPlan::kSumAbs;
  static constexpr bool kNan = kPlan == FirstPassPlan::kMinMax;
};

/// One pass over x keeping the accumulators of kPlan: sum = sum x_i, sum_sq = sum x_i^2,
/// sum_abs = sum |x_i|, wl = sum_{i>=1} |x_i - x_{i-1}|, each summed serially from i = 0 in T;
/// min, max (the first of equal extremes). n >= 1.
template <FirstPassPlan kPlan, class T>
FirstPass<T> RunPlannedFirstPass(std::span<const T> x) {
  using P = FirstPassParts<kPlan>;
  const std::size_t n = x.size();
  T prev = x[0];
  T sum = prev, sum_sq = prev * prev, sum_abs = std::fabs(prev), wl = 0, lo = prev, hi = prev;
  // sum (x_i - x_i): +0 while every sample is finite, NaN from the first NaN or infinite one.
  T not_finite = prev - prev;
  for (std::size_t i = 1; i < n; ++i) {
    const T v = x[i];
    if constexpr (P::kSum) sum += v;
    if constexpr (P::kSumSq) sum_sq += v * v;
    if constexpr (P::kSumAbs) sum_abs += std::fabs(v);
    if constexpr (P::kWl) wl += std::fabs(v - prev);
    if constexpr (P::kExtrema) {
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
    }
    if constexpr (P::kNan) not_finite += v - v;
    prev = v;
  }
  FirstPass<T> p;
  if constexpr (P::kSum) p.sum = sum;
  if constexpr (P::kSumSq) p.sum_sq = sum_sq;
  if constexpr (P::kSumAbs) p.sum_abs = sum_abs;
  if constexpr (P::kWl) p.wl = wl;
  if constexpr (P::kExtrema) {
    p.min = lo;
    p.max = hi;
  }
  if constexpr (P::kNan) p.nan = not_finite != T(0);
  return p;
}

/// The full pass: sum, sum of squares, sum of |x|, waveform length, min, max. n >= 1.
template <class T>
FirstPass<T> RunFirstPass(std::span<const T> x) {
  return RunPlannedFirstPass<FirstPassPlan::kAll>(x);
}

/// The rule that refuses a window, the same under every plan: a sample is NaN or infinite, or the
/// serial sum x_i or sum x_i^2 of the full pass is not finite in T (|x| > 1.3e154 in double
/// overflows the squares, even when only min is asked). A plan without sum_sq proves the squares
/// finite from what it has, with u = eps/2 the unit roundoff and n eps <= 1 (so (1 + u)^n < 1.65):
///   min/max (M = max(-min, max)): a serial sum of n terms in [0, M^2] stays below
///     (1 + u)^n n M^2, finite when n M^2 <= T_max / 8 and n M <= T_max / 8 (the sum x_i too);
///   sum_abs (S = fl(sum |x_i|)): sum x_i^2 <= (sum |x_i|)^2 < 2.8 S^2, finite when S^2 <= T_max / 8,
///     and |fl(sum x_i)| <= S (rounding is monotone);
///   sum_sq finite: |sum x_i| <= sqrt(n sum x_i^2) (Cauchy-Schwarz), far below T_max.
/// Where the bound cannot decide (a huge window, n eps > 1), the full pass decides, exactly.
template <FirstPassPlan kPlan, class T>
bool PassesFiniteRule(const FirstPass<T>& p, std::span<const T> x) {
  const auto full = [x] {
    const FirstPass<T> f = RunFirstPass(x);
    return std::isfinite(f.sum) && std::isfinite(f.sum_sq);
  };
  if constexpr (kPlan == FirstPassPlan::kAll) {
    return std::isfinite(p.sum) && std::isfinite(p.sum_sq);
  } else {
    constexpr T kLimit = std::numeric_limits<T>::max() / T(8);
    const T nn = static_cast<T>(x.size());
    if (!(nn * std::numeric_limits<T>::epsilon() <= T(1))) return full();
    if constexpr (kPlan == FirstPassPlan::kSumSq) {
      return std::isfinite(p.sum_sq);
    } else if constexpr (kPlan == FirstPassPlan::kSumAbs) {
      // A NaN or infinite sample, or sum |x_i| > T_max (then sum x_i^2 >= (sum |x_i|)^2 / n overflows too).
      if (!std::isfinite(p.sum_abs)) return false;
      return p.sum_abs * p.sum_abs <= kLimit || full();
    } else {
      // kMoments: sum is NaN or infinite with any NaN or infinite sample; kWl: so is wl (n >= 2);
      // kMinMax: the NaN flag, and an infinite sample is min or max.
      if constexpr (kPlan == FirstPassPlan::kMoments) {
        if (!std::isfinite(p.sum)) return false;
      } else if constexpr (kPlan == FirstPassPlan::kWl) {
        if (!std::isfinite(p.wl)) return false;
      } else {
        if (p.nan || !std::isfinite(p.min) || !std::isfinite(p.max)) return false;
      }
      const T m = std::max(-p.min, p.max);
      return (m * m * nn <= kLimit && m * nn <= kLimit) || full();
    }
  }
}

/// The mean of a first pass: sum / n, kept inside [min, max]; exactly x_0 for a constant window.
template <class T>
T MeanOf(const FirstPass<T>& p, std::size_t n) {
  if (p.min == p.max) return p.min;
  return std::clamp(p.sum / static_cast<T>(n), p.min, p.max);
}

/// A first pass with the moments plan (sum, min, max) and the finite rule: what the spectra and
/// the correlation need. False when the window is refused.
template <class T>
bool CheckedMomentsPass(std::span<const T> x, FirstPass<T>& p) {
  p = RunPlannedFirstPass<FirstPassPlan::kMoments>(x);
  return PassesFiniteRule<FirstPassPlan::kMoments>(p, x);
}

template <class T>
struct CentredPass {
  T m2 = 0, m3 = 0, m4 = 0, var_dx = 0, var_ddx = 0;
  std::size_t crossings = 0;
};

/// Variance of k values from the sums of their deviations s1 and squared deviations s2 about a
/// point close to their mean (corrected two-pass: (s2 - s1^2 / k) / k), never below 0.
template <class T>
T CorrectedVariance(T s1, T s2, std::size_t k) {
  const T kk = static_cast<T>(k);
  const T v = (s2 - (s1 * s1) / kk) / kk;
  return v > T(0) ? v : T(0);
}

/// m2 = (s2 - s1^2 / n) / n ... as the moments of the centred pass below, from s1 = sum d_i and
/// s2 = sum d_i^2, d_i = x_i - mean, summed serially from i = 0 (the same operations and order).
template <class T>
T CentralM2(T s1, T s2, std::size_t n) {
  const T nn = static_cast<T>(n);
  const T delta = s1 / nn;
  const T m2 = s2 / nn - delta * delta;
  return m2 > T(0) ? m2 : T(0);
}

/// The centred pass reduced to m2 (std and hjorth_activity alone): the m2 of RunCentredPass, bit
/// for bit. A constant window gives 0 without looking at the samples.
template <class T>
CentredPass<T> RunCentredM2Pass(std::span<const T> x, T mean, bool constant) {
  CentredPass<T> r;
  if (constant) return r;
  T d = x[0] - mean;
  T s1 = d, s2 = d * d;
  for (std::size_t i = 1; i < x.size(); ++i) {
    d = x[i] - mean;
    s1 += d;
    s2 += d * d;
  }
  r.m2 = CentralM2(s1, s2, x.size());
  return r;
}

/// One centred pass: central moments m2, m3, m4 of x, var(dx), var(ddx) and the sign changes of
/// x - mean. A constant window gives all zeros without looking at the samples.
template <class T>
CentredPass<T> RunCentredPass(std::span<const T> x, T mean, bool constant) {
  CentredPass<T> r;
  const std::size_t n = x.size();
  if (constant) return r;
  // Mean differences by telescoping: one rounding instead of n.
  const T mean_dx = n >= 2 ? (x[n - 1] - x[0]) / static_cast<T>(n - 1) : T(0);
  const T mean_ddx = n >= 3 ? ((x[n - 1] - x[n - 2]) - (x[1] - x[0])) / static_cast<T>(n - 2) : T(0);
  T d = x[0] - mean;
  T d2 = d * d;
  T s1 = d, s2 = d2, s3 = d2 * d, s4 = d2 * d2;
  T e1 = 0, e2 = 0, g1 = 0, g2 = 0;
  std::size_t crossings = 0;
  T d_prev = d;
  T dx_prev = 0;
  if (n >= 2) {
    d = x[1] - mean;
    d2 = d * d;
    s1 += d;
    s2 += d2;
    s3 += d2 * d;
    s4 += d2 * d2;
    crossings += static_cast<std::size_t>((d < T(0) && d_prev > T(0)) || (d > T(0) && d_prev < T(0)));
    d_prev = d;
    dx_prev = x[1] - x[0];
    const T e = dx_prev - mean_dx;
    e1 = e;
    e2 = e * e;
  }
  for (std::size_t i = 2; i < n; ++i) {
    d = x[i] - mean;
    d2 = d * d;
    s1 += d;
    s2 += d2;
    s3 += d2 * d;
    s4 += d2 * d2;
    crossings += static_cast<std::size_t>((d < T(0) && d_prev > T(0)) || (d > T(0) && d_prev < T(0)));
    d_prev = d;
    const T dx = x[i] - x[i - 1];
    const T e = dx - mean_dx;
    e1 += e;
    e2 += e * e;
    const T g = (dx - dx_prev) - mean_ddx;
    g1 += g;
    g2 += g * g;
    dx_prev = dx;
  }
  // Moments about the mean from moments about `mean`, whose residual offset is delta = s1 / n.
  const T nn = static_cast<T>(n);
  const T delta = s1 / nn;
  const T a2 = s2 / nn, a3 = s3 / nn, a4 = s4 / nn;
  const T dd = delta * delta;
  r.m2 = CentralM2(s1, s2, n);
  r.m3 = a3 - T(3) * delta * a2 + T(2) * dd * delta;
  r.m4 = a4 - T(4) * delta * a3 + T(6) * dd * a2 - T(3) * dd * dd;
  if (r.m4 < T(0)) r.m4 = T(0);
  if (n >= 2) r.var_dx = CorrectedVariance(e1, e2, n - 1);
  if (n >= 3) r.var_ddx = CorrectedVariance(g1, g2, n - 2);
  r.crossings = crossings;
  return r;
}

constexpr bool NeedsCentredPass(WindowStat s) {
  switch (s) {
    case WindowStat::kMean:
    case WindowStat::kMin:
    case WindowStat::kMax:
    case WindowStat::kRms:
    case WindowStat::kMav:
    case WindowStat::kWaveformLength:
    case WindowStat::kSpectralCentroid:
      return false;
    default:
      return true;
  }
}

constexpr const char* TooFewSamplesMessage(WindowStat s) {
  switch (s) {
    case WindowStat::kWaveformLength:
      return "x: wl needs a window of at least 2 samples";
    case WindowStat::kZeroCrossingRate:
      return "x: zcr needs a window of at least 2 samples";
    case WindowStat::kHjorthMobility:
      return "x: hjorth_mobility needs a window of at least 2 samples";
    case WindowStat::kHjorthComplexity:
      return "x: hjorth_complexity needs a window of at least 3 samples";
    default:
      return "x must not be empty";
  }
}

enum class CentredPassPlan : std::uint8_t { kNone = 0, kM2, kAll };

/// What a set of statistics computes: the first-pass accumulators, the centred pass, the FFT.
struct WindowStatsPlan {
  FirstPassPlan first = FirstPassPlan::kAll;
  CentredPassPlan centred = CentredPassPlan::kNone;
  bool centroid = false;
};

/// The plan of `which` for n-sample windows, with the checks of ComputeWindowStats (in its order).
/// Needs: mean, and every centred or spectral statistic (they remove the mean, and skip a constant
/// window): sum, min, max. min, max: min, max. rms: sum_sq. mav: sum_abs. wl: wl. One of the
/// single-sum plans when the needs fit it, else every accumulator (one loop); std and
/// hjorth_activity alone centre for m2 only.
constexpr core::Expected<WindowStatsPlan> PlanWindowStats(std::size_t n, std::span<const WindowStat> which) {
  if (n == 0) return core::Error{"x must not be empty"};
  bool moments = false, extrema = false, sum_sq = false, sum_abs = false, wl = false;
  WindowStatsPlan plan;
  bool m2_only = true;
  bool centred = false;
  for (const WindowStat s : which) {
    if (static_cast<std::size_t>(s) >= kNumWindowStats) {
      return core::Error{"which holds a value that is not a WindowStat"};
    }
    if (n < WindowStatMinSamples(s)) return core::Error{TooFewSamplesMessage(s)};
    switch (s) {
      case WindowStat::kMin:
      case WindowStat::kMax:
        extrema = true;
        break;
      case WindowStat::kRms:
        sum_sq = true;
        break;
      case WindowStat::kMav:
        sum_abs = true;
        break;
      case WindowStat::kWaveformLength:
        wl = true;
        break;
      default:
        moments = true;
        break;
    }
    if (NeedsCentredPass(s)) {
      centred = true;
      m2_only = m2_only && (s == WindowStat::kStd || s == WindowStat::kHjorthActivity);
    }
    plan.centroid = plan.centroid || s == WindowStat::kSpectralCentroid;
  }
  const int sums = int{moments} + int{sum_sq} + int{sum_abs} + int{wl};
  if (sums == 0) {
    plan.first = FirstPassPlan::kMinMax;
  } else if (sums == 1 && moments) {
    plan.first = FirstPassPlan::kMoments;
  } else if (sums == 1 && wl) {
    plan.first = FirstPassPlan::kWl;
  } else if (sums == 1 && !extrema) {
    plan.first = sum_sq ? FirstPassPlan::kSumSq : FirstPassPlan::kSumAbs;
  } else {
    plan.first = FirstPassPlan::kAll;
  }
  plan.centred = !centred ? CentredPassPlan::kNone : m2_only ? CentredPassPlan::kM2 : CentredPassPlan::kAll;
  return plan;
}

template <class T>
FirstPass<T> RunFirstPassOfPlan(FirstPassPlan plan, std::span<const T> x) {
  switch (plan) {
    case FirstPassPlan::kMoments:
      return RunPlannedFirstPass<FirstPassPlan::kMoments>(x);
    case FirstPassPlan::kMinMax:
      return RunPlannedFirstPass<FirstPassPlan::kMinMax>(x);
    case FirstPassPlan::kSumSq:
      return RunPlannedFirstPass<FirstPassPlan::kSumSq>(x);
    case FirstPassPlan::kSumAbs:
      return RunPlannedFirstPass<FirstPassPlan::kSumAbs>(x);
    case FirstPassPlan::kWl:
      return RunPlannedFirstPass<FirstPassPlan::kWl>(x);
    case FirstPassPlan::kAll:
      break;
  }
  return RunFirstPass(x);
}

template <class T>
bool PassesFiniteRuleOfPlan(FirstPassPlan plan, const FirstPass<T>& p, std::span<const T> x) {
  switch (plan) {
    case FirstPassPlan::kMoments:
      return PassesFiniteRule<FirstPassPlan::kMoments>(p, x);
    case FirstPassPlan::kMinMax:
      return PassesFiniteRule<FirstPassPlan::kMinMax>(p, x);
    case FirstPassPlan::kSumSq:
      return PassesFiniteRule<FirstPassPlan::kSumSq>(p, x);
    case FirstPassPlan::kSumAbs:
      return PassesFiniteRule<FirstPassPlan::kSumAbs>(p, x);
    case FirstPassPlan::kWl:
      return PassesFiniteRule<FirstPassPlan::kWl>(p, x);
    case FirstPassPlan::kAll:
      break;
  }
  return PassesFiniteRule<FirstPassPlan::kAll>(p, x);
}

/// Everything after the first pass p of x under `plan`: the finite rule, the centred pass, the
/// spectrum, and out[i] = which[i]. `sp` is the validated spectral configuration when plan.centroid.
template <class T>
core::Expected<std::size_t> FinishWindowStats(std::span<const T> x, std::span<const WindowStat> which, std::span<T> out,
                                              const WindowStatsPlan& plan, const FirstPass<T>& p,
                                              const SpectralConfig* spectral, SpectralScratch<T>* scratch,
                                              const ValidSpectral<T>& sp) {
  const std::size_t n = x.size();
  // NaN or infinity anywhere, or an overflowing window (PassesFiniteRule).
  if (!PassesFiniteRuleOfPlan(plan.first, p, x)) {
    return core::Error{"x must be finite (a sample is NaN or infinite, or the sums overflow)"};
  }
  const bool constant = p.min == p.max;
  const T mean = plan.first == FirstPassPlan::kAll || plan.first == FirstPassPlan::kMoments ? MeanOf(p, n) : T(0);
  CentredPass<T> c;
  if (plan.centred == CentredPassPlan::kM2) c = RunCentredM2Pass(x, mean, constant);
  if (plan.centred == CentredPassPlan::kAll) c = RunCentredPass(x, mean, constant);
  T centroid = 0;
  if (plan.centroid && !constant) {
    centroid = CentroidFromScratch(SpectrumOf(x, mean, spectral->window, sp.nfft, *scratch), sp.nfft, sp.fs);
  }

  const T nn = static_cast<T>(n);
  const T mobility = c.m2 > T(0) ? std::sqrt(c.var_dx / c.m2) : T(0);
  for (std::size_t i = 0; i < which.size(); ++i) {
    T v = 0;
    switch (which[i]) {
      case WindowStat::kMean:
        v = mean;
        break;
      case WindowStat::kStd:
        v = std::sqrt(c.m2);
        break;
      case WindowStat::kMin:
        v = p.min;
        break;
      case WindowStat::kMax:
        v = p.max;
        break;
      case WindowStat::kRms:
        v = std::sqrt(p.sum_sq / nn);
        break;
      case WindowStat::kMav:
        v = p.sum_abs / nn;
        break;
      case WindowStat::kWaveformLength:
        v = p.wl;
        break;
      case WindowStat::kSkewness: {
        const T den = c.m2 * std::sqrt(c.m2);
        v = den > T(0) ? c.m3 / den : T(0);
        break;
      }
      case WindowStat::kKurtosis: {
        const T den = c.m2 * c.m2;
        v = den > T(0) ? c.m4 / den - T(3) : T(0);
        break;
      }
      case WindowStat::kZeroCrossingRate:
        v = static_cast<T>(c.crossings) / static_cast<T>(n - 1);
        break;
      case WindowStat::kHjorthActivity:
        v = c.m2;
        break;
      case WindowStat::kHjorthMobility:
        v = mobility;
        break;
      case WindowStat::kHjorthComplexity: {
        const T mobility_dx = c.var_dx > T(0) ? std::sqrt(c.var_ddx / c.var_dx) : T(0);
        v = mobility > T(0) ? mobility_dx / mobility : T(0);
        break;
      }
      case WindowStat::kSpectralCentroid:
        v = centroid;
        break;
    }
    if (!std::isfinite(v)) {
      return core::Error{"x: a descriptor overflowed T (scale the signal down)"};
    }
    out[i] = v;
  }
  return which.size();
}

template <class T>
core::Expected<std::size_t> ComputeWindowStatsImpl(std::span<const T> x, std::span<const WindowStat> which,
                                                   std::span<T> out, const SpectralConfig* spectral,
                                                   SpectralScratch<T>* scratch) {
  const std::size_t n = x.size();
  if (n == 0) return core::Error{"x must not be empty"};
  if (out.size() < which.size()) return core::Error{"out must hold one value per entry of which"};
  const auto plan = PlanWindowStats(n, which);
  if (!plan) return plan.error();
  ValidSpectral<T> sp{0, T(0)};
  if (plan->centroid) {
    if (spectral == nullptr) {
      return core::Error{"which: spectral_centroid needs a SpectralConfig and scratch"};
    }
    auto v = ValidateSpectral<T>(n, *spectral, scratch != nullptr ? scratch->data.size() : 0);
    if (!v) return v.error();
    sp = *v;
  }
  return FinishWindowStats(x, which, out, *plan, RunFirstPassOfPlan(plan->first, x), spectral, scratch, sp);
}

template <class T>
core::Expected<T> OneStat(std::span<const T> x, WindowStat s) {
  T v = 0;
  const std::array<WindowStat, 1> which = {s};
  auto r = ComputeWindowStatsImpl<T>(x, which, std::span<T>(&v, 1), nullptr, {});
  if (!r) return r.error();
  return v;
}

// ---- many windows at once

/// Two lanes of T (GCC/Clang vector extensions; scalar code where the target has no vectors).
template <class T>
struct Lanes;
template <>
struct Lanes<double> {
  typedef double V __attribute__((vector_size(16)));           // NOLINT(modernize-use-using): attribute placement
  typedef std::int64_t Mask __attribute__((vector_size(16)));  // NOLINT(modernize-use-using)
  static constexpr std::int64_t kAbs = INT64_MAX;
};
template <>
struct Lanes<float> {
  typedef float V __attribute__((vector_size(8)));            // NOLINT(modernize-use-using): attribute placement
  typedef std::int32_t Mask __attribute__((vector_size(8)));  // NOLINT(modernize-use-using)
  static constexpr std::int32_t kAbs = INT32_MAX;
};

/// The accumulators of RunPlannedFirstPass, one window per lane of V.
template <class V>
struct LaneSums {
  V prev, sum, sum_sq, sum_abs, wl, lo, hi, not_finite;
};

/// The first sample v of each lane's window (the initial values of RunPlannedFirstPass).
template <class V, class Mask, auto kAbs>
[[gnu::always_inline]] inline void LaneStart(LaneSums<V>& a, const V& v) {
  a.prev = a.sum = a.lo = a.hi = v;
  a.sum_sq = v * v;
  a.sum_abs = __builtin_bit_cast(V, __builtin_bit_cast(Mask, v) & kAbs);  // |v|: the sign bit cleared
  a.wl = V{};
  a.not_finite = v - v;
}

/// The next sample v of each lane's window: the loop body of RunPlannedFirstPass, per lane.
template <FirstPassPlan kPlan, class V, class Mask, auto kAbs>
[[gnu::always_inline]] inline void LaneStep(LaneSums<V>& a, const V& v) {
  using P = FirstPassParts<kPlan>;
  if constexpr (P::kSum) a.sum += v;
  if constexpr (P::kSumSq) a.sum_sq += v * v;
  if constexpr (P::kSumAbs) a.sum_abs += __builtin_bit_cast(V, __builtin_bit_cast(Mask, v) & kAbs);
  if constexpr (P::kWl) {
    const V d = v - a.prev;
    a.wl += __builtin_bit_cast(V, __builtin_bit_cast(Mask, d) & kAbs);
  }
  if constexpr (P::kExtrema) {
    a.lo = v < a.lo ? v : a.lo;
    a.hi = v > a.hi ? v : a.hi;
  }
  if constexpr (P::kNan) a.not_finite += v - v;
  a.prev = v;
}

/// The FirstPass of lane h.
template <FirstPassPlan kPlan, class T, class V>
[[gnu::always_inline]] inline void LaneStore(const LaneSums<V>& a, std::size_t h, FirstPass<T>& p) {
  using P = FirstPassParts<kPlan>;
  p = FirstPass<T>{};
  if constexpr (P::kSum) p.sum = a.sum[h];
  if constexpr (P::kSumSq) p.sum_sq = a.sum_sq[h];
  if constexpr (P::kSumAbs) p.sum_abs = a.sum_abs[h];
  if constexpr (P::kWl) p.wl = a.wl[h];
  if constexpr (P::kExtrema) {
    p.min = a.lo[h];
    p.max = a.hi[h];
  }
  if constexpr (P::kNan) p.nan = a.not_finite[h] != T(0);
}

inline constexpr std::size_t kLaneWindows = 8;  // windows per call of a lane kernel

/// RunPlannedFirstPass<kPlan> of the kLaneWindows windows w_j = x + j hop of `length` samples,
/// computed side by side in 4 groups of 2 lanes: lane j runs exactly the serial loop of window j
/// (the same operations in the same order, so the same bits), and the independent lanes fill the
/// floating-point units that one serial sum leaves waiting on its previous addition. Samples i and
/// i + 1 of the two windows of a group are loaded as two pairs and transposed into (a_i, b_i) and
/// (a_{i+1}, b_{i+1}), which are then taken in that order.
template <FirstPassPlan kPlan, class T>
void RunFirstPassLanes(const T* x, std::size_t length, std::size_t hop, FirstPass<T>* out) {
  using V = typename Lanes<T>::V;
  using Mask = typename Lanes<T>::Mask;
  constexpr auto kAbs = Lanes<T>::kAbs;
  constexpr std::size_t kGroups = kLaneWindows / 2;
  const T* a[kGroups];
  const T* b[kGroups];
  LaneSums<V> acc[kGroups];
  for (std::size_t g = 0; g < kGroups; ++g) {
    a[g] = x + 2 * g * hop;
    b[g] = a[g] + hop;
    LaneStart<V, Mask, kAbs>(acc[g], V{a[g][0], b[g][0]});
  }
  std::size_t i = 1;
  for (; i + 2 <= length; i += 2) {
    for (std::size_t g = 0; g < kGroups; ++g) {
      V pa;
      V pb;
      std::memcpy(&pa, a[g] + i, sizeof(V));
      std::memcpy(&pb, b[g] + i, sizeof(V));
      LaneStep<kPlan, V, Mask, kAbs>(acc[g], V{pa[0], pb[0]});
      LaneStep<kPlan, V, Mask, kAbs>(acc[g], V{pa[1], pb[1]});
    }
  }
  for (; i < length; ++i) {
    for (std::size_t g = 0; g < kGroups; ++g) LaneStep<kPlan, V, Mask, kAbs>(acc[g], V{a[g][i], b[g][i]});
  }
  for (std::size_t g = 0; g < kGroups; ++g) {
    for (std::size_t h = 0; h < 2; ++h) LaneStore<kPlan>(acc[g], h, out[2 * g + h]);
  }
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define UNDERFOOT_FIRST_PASS_AVX2
typedef double LaneV4 __attribute__((vector_size(32)));           // NOLINT(modernize-use-using): attribute placement
typedef std::int64_t LaneMask4 __attribute__((vector_size(32)));  // NOLINT(modernize-use-using)

/// RunFirstPassLanes for double with AVX2 (chosen at run time where the CPU has it): 2 groups of 4
/// lanes, samples i..i+3 of the 4 windows of a group loaded as 4 rows and transposed (4x4) into 4
/// columns taken in order. The same operations on the same values: the same bits as the baseline.
template <FirstPassPlan kPlan>
__attribute__((target("avx2"))) void RunFirstPassLanesAvx2(const double* x, std::size_t length, std::size_t hop,
                                                           FirstPass<double>* out) {
  using V = LaneV4;
  constexpr std::int64_t kAbs = INT64_MAX;
  constexpr std::size_t kGroups = kLaneWindows / 4;
  const double* w[kGroups][4];
  LaneSums<V> acc[kGroups];
  for (std::size_t g = 0; g < kGroups; ++g) {
    for (std::size_t j = 0; j < 4; ++j) w[g][j] = x + (4 * g + j) * hop;
    LaneStart<V, LaneMask4, kAbs>(acc[g], V{w[g][0][0], w[g][1][0], w[g][2][0], w[g][3][0]});
  }
  std::size_t i = 1;
  for (; i + 4 <= length; i += 4) {
    for (std::size_t g = 0; g < kGroups; ++g) {
      V r0;
      V r1;
      V r2;
      V r3;
      std::memcpy(&r0, w[g][0] + i, sizeof(V));
      std::memcpy(&r1, w[g][1] + i, sizeof(V));
      std::memcpy(&r2, w[g][2] + i, sizeof(V));
      std::memcpy(&r3, w[g][3] + i, sizeof(V));
      const V t0 = __builtin_shufflevector(r0, r1, 0, 4, 2, 6);
      const V t1 = __builtin_shufflevector(r0, r1, 1, 5, 3, 7);
      const V t2 = __builtin_shufflevector(r2, r3, 0, 4, 2, 6);
      const V t3 = __builtin_shufflevector(r2, r3, 1, 5, 3, 7);
      LaneStep<kPlan, V, LaneMask4, kAbs>(acc[g], __builtin_shufflevector(t0, t2, 0, 1, 4, 5));  // samples i
      LaneStep<kPlan, V, LaneMask4, kAbs>(acc[g], __builtin_shufflevector(t1, t3, 0, 1, 4, 5));  // i + 1
      LaneStep<kPlan, V, LaneMask4, kAbs>(acc[g], __builtin_shufflevector(t0, t2, 2, 3, 6, 7));  // i + 2
      LaneStep<kPlan, V, LaneMask4, kAbs>(acc[g], __builtin_shufflevector(t1, t3, 2, 3, 6, 7));  // i + 3
    }
  }
  for (; i < length; ++i) {
    for (std::size_t g = 0; g < kGroups; ++g) {
      LaneStep<kPlan, V, LaneMask4, kAbs>(acc[g], V{w[g][0][i], w[g][1][i], w[g][2][i], w[g][3][i]});
    }
  }
  for (std::size_t g = 0; g < kGroups; ++g) {
    for (std::size_t h = 0; h < 4; ++h) LaneStore<kPlan>(acc[g], h, out[4 * g + h]);
  }
}

/// Whether this CPU runs RunFirstPassLanesAvx2.
inline bool FirstPassHasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2") != 0;
  return has;
}
#endif

template <FirstPassPlan kPlan, class T>
void RunFirstPassLanesBest(const T* x, std::size_t length, std::size_t hop, FirstPass<T>* out) {
#if defined(UNDERFOOT_FIRST_PASS_AVX2)
  if constexpr (std::is_same_v<T, double>) {
    if (FirstPassHasAvx2()) return RunFirstPassLanesAvx2<kPlan>(x, length, hop, out);
  }
#endif
  RunFirstPassLanes<kPlan>(x, length, hop, out);
}

template <class T>
void RunFirstPassLanesOfPlan(FirstPassPlan plan, const T* x, std::size_t length, std::size_t hop, FirstPass<T>* out) {
  switch (plan) {
    case FirstPassPlan::kMoments:
      return RunFirstPassLanesBest<FirstPassPlan::kMoments>(x, length, hop, out);
    case FirstPassPlan::kMinMax:
      return RunFirstPassLanesBest<FirstPassPlan::kMinMax>(x, length, hop, out);
    case FirstPassPlan::kSumSq:
      return RunFirstPassLanesBest<FirstPassPlan::kSumSq>(x, length, hop, out);
    case FirstPassPlan::kSumAbs:
      return RunFirstPassLanesBest<FirstPassPlan::kSumAbs>(x, length, hop, out);
    case FirstPassPlan::kWl:
      return RunFirstPassLanesBest<FirstPassPlan::kWl>(x, length, hop, out);
    case FirstPassPlan::kAll:
      break;
  }
  RunFirstPassLanesBest<FirstPassPlan::kAll>(x, length, hop, out);
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Several descriptors at once (the hot path)

/// out[i] = the descriptor which[i] of the window x; returns which.size().
/// The passes are planned for `which` (detail::PlanWindowStats): one first pass keeping only the
/// sums the statistics need (mean and the centred ones: sum, min, max; min/max: min, max; rms:
/// sum x^2; mav: sum |x|; wl: wl; several of these: all of them in one loop), and one centred pass
/// (m2 only for std / hjorth_activity alone; m2, m3, m4, var(dx), var(ddx) and zero crossings for
/// skewness, kurtosis, zcr or Hjorth mobility/complexity). A statistic has the same bits whatever
/// else is asked, and a window is refused by one rule whatever is asked (detail::PassesFiniteRule:
/// a NaN or infinite sample, or an overflowing sum x or sum x^2). Every single-descriptor function
/// below returns bit for bit the value this gives.
/// Errors: x empty or too short for a stat (WindowStatMinSamples), x not finite, out too small,
/// spectral_centroid requested (it needs the overload with a SpectralConfig), a result overflowing.
template <class T>
core::Expected<std::size_t> ComputeWindowStats(std::span<const T> x, std::span<const WindowStat> which,
                                               std::span<T> out) {
  return detail::ComputeWindowStatsImpl<T>(x, which, out, nullptr, nullptr);
}

/// As above, and spectral_centroid from `spectral` with the caller's scratch of at least
/// SpectralScratchSize(nfft) complex values (the FFT runs only if spectral_centroid is in which;
/// the configuration is validated only then).
template <class T>
core::Expected<std::size_t> ComputeWindowStats(std::span<const T> x, std::span<const WindowStat> which,
                                               std::span<T> out, const SpectralConfig& spectral,
                                               std::span<Complex<T>> scratch) {
  SpectralScratch<T> s(scratch);
  return detail::ComputeWindowStatsImpl<T>(x, which, out, &spectral, &s);
}

/// As above with a SpectralScratch: its twiddles and spectrum are reused when they match, and it
/// keeps this window's spectrum for the next spectral descriptor of the same samples.
template <class T>
core::Expected<std::size_t> ComputeWindowStats(std::span<const T> x, std::span<const WindowStat> which,
                                               std::span<T> out, const SpectralConfig& spectral,
                                               SpectralScratch<T>& scratch) {
  return detail::ComputeWindowStatsImpl<T>(x, which, out, &spectral, &scratch);
}

/// Windows of one signal: window k is x[k hop, k hop + length), k < count (rows of a matrix:
/// hop = length).
struct WindowGrid {
  std::size_t length = 0;
  std::size_t hop = 0;
  std::size_t count = 0;
};

/// out[k * which.size() + i] = the descriptor which[i] of window k of `grid`, for every window:
/// the values ComputeWindowStats gives each window alone, bit for bit (also the errors). The first
/// pass runs over detail::kLaneWindows windows side by side (detail::RunFirstPassLanes: each window
/// still sums its samples serially, in order), which is what lets one cheap statistic over many
/// windows run at the machine's throughput instead of the latency of one serial sum.
/// Errors: those ComputeWindowStats gives the first window that has one (its index in
/// *failed_window when given; the windows before it are written), spectral_centroid (use the
/// spectral overload per window), a grid outside x (length 0, hop 0 with count > 1, x shorter than
/// the last window), out smaller than count * which.size().
template <class T>
core::Expected<std::size_t> ComputeWindowStatsOfWindows(std::span<const T> x, const WindowGrid& grid,
                                                        std::span<const WindowStat> which, std::span<T> out,
                                                        std::size_t* failed_window = nullptr) {
  if (failed_window != nullptr) *failed_window = 0;
  if (grid.count == 0) return std::size_t{0};
  if (grid.length == 0) return core::Error{"x must not be empty"};
  if (grid.count > 1 && grid.hop == 0) return core::Error{"grid.hop must be >= 1 for more than one window"};
  if (grid.length > x.size() || (grid.count > 1 && grid.count - 1 > (x.size() - grid.length) / grid.hop)) {
    return core::Error{"x is shorter than the last window of grid"};
  }
  const std::size_t s = which.size();
  if (s != 0 && out.size() / s < grid.count) {
    return core::Error{"out must hold grid.count * which.size() values"};
  }
  const auto plan = detail::PlanWindowStats(grid.length, which);
  if (!plan) return plan.error();
  if (plan->centroid) return core::Error{"which: spectral_centroid needs a SpectralConfig and scratch"};
  const detail::ValidSpectral<T> no_spectrum{0, T(0)};
  const auto finish = [&](std::size_t k, const detail::FirstPass<T>& p) {
    return detail::FinishWindowStats<T>(x.subspan(k * grid.hop, grid.length), which, out.subspan(k * s, s), *plan, p,
                                        nullptr, nullptr, no_spectrum);
  };
  std::array<detail::FirstPass<T>, detail::kLaneWindows> p;
  std::size_t k = 0;
  for (; k + detail::kLaneWindows <= grid.count; k += detail::kLaneWindows) {
    detail::RunFirstPassLanesOfPlan(plan->first, x.data() + k * grid.hop, grid.length, grid.hop, p.data());
    for (std::size_t j = 0; j < detail::kLaneWindows; ++j) {
      const auto r = finish(k + j, p[j]);
      if (!r) {
        if (failed_window != nullptr) *failed_window = k + j;
        return r.error();
      }
    }
  }
  for (; k < grid.count; ++k) {
    const auto r = finish(k, detail::RunFirstPassOfPlan(plan->first, x.subspan(k * grid.hop, grid.length)));
    if (!r) {
      if (failed_window != nullptr) *failed_window = k;
      return r.error();
    }
  }
  return grid.count;
}

// ---------------------------------------------------------------------------------------------
// One descriptor (same numbers as ComputeWindowStats). Call as Mean<double>(v) or with a span.

/// 1/n sum x_i (exactly x_0 for a constant window; kept inside [min, max]).
template <class T>
core::Expected<T> Mean(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kMean);
}

/// Population standard deviation sqrt(m2), ddof = 0 (np.std).
template <class T>
core::Expected<T> StandardDeviation(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kStd);
}

template <class T>
core::Expected<T> Minimum(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kMin);
}

template <class T>
core::Expected<T> Maximum(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kMax);
}

/// sqrt(1/n sum x_i^2) (no mean removal).
template <class T>
core::Expected<T> RootMeanSquare(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kRms);
}

/// 1/n sum |x_i| (Hudgins 1993 "mean absolute value").
template <class T>
core::Expected<T> MeanAbsoluteValue(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kMav);
}

/// sum_{i=1}^{n-1} |x_i - x_{i-1}| (Hudgins 1993 "waveform length"); n >= 2.
template <class T>
core::Expected<T> WaveformLength(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kWaveformLength);
}

/// m3 / m2^1.5 (scipy.stats.skew, bias=True); 0 when m2 = 0.
template <class T>
core::Expected<T> Skewness(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kSkewness);
}

/// Excess kurtosis m4 / m2^2 - 3 (scipy.stats.kurtosis, fisher=True, bias=True); 0 when m2 = 0.
template <class T>
core::Expected<T> Kurtosis(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kKurtosis);
}

/// Sign changes of x - mean between consecutive samples, / (n - 1); n >= 2. A sample exactly at
/// the mean is no crossing (the product (x_i - m)(x_{i-1} - m) is 0); signs are compared directly,
/// so tiny values whose product would underflow still count.
template <class T>
core::Expected<T> ZeroCrossingRate(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kZeroCrossingRate);
}

/// Hjorth (1970) activity: var(x) = m2.
template <class T>
core::Expected<T> HjorthActivity(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kHjorthActivity);
}

/// Hjorth (1970) mobility sqrt(var(dx) / var(x)), dx_i = x_i - x_{i-1}, population variances;
/// 0 when var(x) = 0; n >= 2.
template <class T>
core::Expected<T> HjorthMobility(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kHjorthMobility);
}

/// Hjorth (1970) complexity mobility(dx) / mobility(x); mobility(dx) = sqrt(var(ddx) / var(dx)) is
/// 0 when var(dx) = 0 and the ratio is 0 when mobility(x) = 0; n >= 3. Ill-conditioned when
/// var(dx) is close to 0 (a near-ramp): the value is then that of the rounding in dx.
template <class T>
core::Expected<T> HjorthComplexity(std::span<const T> x) {
  return detail::OneStat(x, WindowStat::kHjorthComplexity);
}

// ---------------------------------------------------------------------------------------------
// Spectra

/// In-place forward DFT X_k = sum_j z_j exp(-2 pi i j k / m) of data (m = data.size() a power of
/// two, iterative radix-2, O(m log m)), with twiddle_scratch of at least m/2 values. Returns m.
template <class T>
core::Expected<std::size_t> ComplexFft(std::span<Complex<T>> data, std::span<Complex<T>> twiddle_scratch) {
  const std::size_t m = data.size();
  if (!IsPowerOfTwo(m)) return core::Error{"data: the FFT length must be a power of two"};
  if (twiddle_scratch.size() < m / 2) {
    return core::Error{"twiddle_scratch must hold data.size() / 2 complex values"};
  }
  detail::FillTwiddles(twiddle_scratch.data(), m);
  detail::FftInPlace(data.data(), m, twiddle_scratch.data(), 1);
  return m;
}

/// The one-sided power spectrum P_k, k = 0..nfft/2, of SpectralConfig into out (at least
/// NumSpectrumBins(nfft) values). Returns the number of bins. A constant window has P = 0.
template <class T>
core::Expected<std::size_t> PowerSpectrum(std::span<const T> x, const SpectralConfig& config, std::span<T> out,
                                          std::span<Complex<T>> scratch) {
  if (x.empty()) return core::Error{"x must not be empty"};
  auto v = detail::ValidateSpectral<T>(x.size(), config, scratch.size());
  if (!v) return v.error();
  const std::size_t nfft = v->nfft;
  const std::size_t bins = NumSpectrumBins(nfft);
  if (out.size() < bins) return core::Error{"out must hold NumSpectrumBins(nfft) values"};
  detail::FirstPass<T> p;
  if (!detail::CheckedMomentsPass(x, p)) {
    return core::Error{"x must be finite (a sample is NaN or infinite, or the sums overflow)"};
  }
  if (p.min == p.max) {
    std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(bins), T(0));
    return bins;
  }
  detail::PowerSpectrumIntoScratch(x, detail::MeanOf(p, x.size()), config.window, nfft, scratch.data());
  for (std::size_t k = 0; k < bins; ++k) out[k] = detail::PowerAt(scratch.data(), k, nfft);
  for (std::size_t k = 0; k < bins; ++k) {
    if (!std::isfinite(out[k])) return core::Error{"x: the power spectrum overflowed T"};
  }
  return bins;
}

/// out[b] = sum of P_k over the bins of bands[b] (see FrequencyBand for the bin convention), for
/// the power spectrum of SpectralConfig. Returns bands.size().
/// Errors: empty or non-finite x, bad config or scratch, a band outside 0 <= lo < hi <= fs/2,
/// out smaller than bands.
template <class T>
core::Expected<std::size_t> BandEnergies(std::span<const T> x, const SpectralConfig& config,
                                         std::span<const FrequencyBand> bands, std::span<T> out,
                                         SpectralScratch<T>& scratch) {
  if (x.empty()) return core::Error{"x must not be empty"};
  auto v = detail::ValidateSpectral<T>(x.size(), config, scratch.data.size());
  if (!v) return v.error();
  if (out.size() < bands.size()) return core::Error{"out must hold one value per band"};
  const double nyquist = config.sample_rate_hz / 2.0;
  for (const FrequencyBand& b : bands) {
    if (!(std::isfinite(b.lo_hz) && std::isfinite(b.hi_hz) && b.lo_hz >= 0.0 && b.lo_hz < b.hi_hz &&
          b.hi_hz <= nyquist)) {
      return core::Error{"bands: each band needs 0 <= lo_hz < hi_hz <= sample_rate_hz / 2"};
    }
  }
  detail::FirstPass<T> p;
  if (!detail::CheckedMomentsPass(x, p)) {
    return core::Error{"x must be finite (a sample is NaN or infinite, or the sums overflow)"};
  }
  if (p.min == p.max) {
    std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(bands.size()), T(0));
    return bands.size();
  }
  const std::size_t nfft = v->nfft;
  const T fs = v->fs;
  const Complex<T>* s = detail::SpectrumOf(x, detail::MeanOf(p, x.size()), config.window, nfft, scratch);
  const std::size_t last = nfft / 2;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    const T lo = static_cast<T>(bands[b].lo_hz);
    const T hi = static_cast<T>(bands[b].hi_hz);
    const bool closed_top = bands[b].hi_hz == nyquist;
    // First bin with f_k >= lo: estimate, then settle on the exact comparison.
    const T estimate = std::ceil((lo * static_cast<T>(nfft)) / fs);
    std::size_t k = std::min(static_cast<std::size_t>(estimate), last + 1);
    while (k > 0 && detail::BinFrequency(k - 1, fs, nfft) >= lo) --k;
    while (k <= last && detail::BinFrequency(k, fs, nfft) < lo) ++k;
    T e = 0;
    for (; k <= last; ++k) {
      const T f = detail::BinFrequency(k, fs, nfft);
      if (!(f < hi || (closed_top && f <= hi))) break;
      e += detail::PowerAt(s, k, nfft);
    }
    if (!std::isfinite(e)) return core::Error{"x: a band energy overflowed T"};
    out[b] = e;
  }
  return bands.size();
}

/// As above with a plain scratch of at least SpectralScratchSize(nfft) complex values.
template <class T>
core::Expected<std::size_t> BandEnergies(std::span<const T> x, const SpectralConfig& config,
                                         std::span<const FrequencyBand> bands, std::span<T> out,
                                         std::span<Complex<T>> scratch) {
  SpectralScratch<T> s(scratch);
  return BandEnergies<T>(x, config, bands, out, s);
}

/// sum_k f_k P_k / sum_k P_k over k = 0..nfft/2 (0 when there is no power, e.g. a constant
/// window), for the power spectrum of SpectralConfig; in Hz.
template <class T>
core::Expected<T> SpectralCentroid(std::span<const T> x, const SpectralConfig& config, std::span<Complex<T>> scratch) {
  T v = 0;
  const std::array<WindowStat, 1> which = {WindowStat::kSpectralCentroid};
  SpectralScratch<T> s(scratch);
  auto r = detail::ComputeWindowStatsImpl<T>(x, which, std::span<T>(&v, 1), &config, &s);
  if (!r) return r.error();
  return v;
}

// ---------------------------------------------------------------------------------------------
// Cross-channel

/// Pearson correlation of two equal-length windows, cov(x, y) / (std(x) std(y)) as np.corrcoef
/// (clipped to [-1, 1]); 0 when either window is constant or has zero variance. Two-pass with the
/// corrected two-pass residual removal.
template <class T>
core::Expected<T> PearsonCorrelation(std::span<const T> x, std::span<const T> y) {
  const std::size_t n = x.size();
  if (n == 0) return core::Error{"x must not be empty"};
  if (y.size() != n) return core::Error{"y must have the length of x"};
  detail::FirstPass<T> px;
  detail::FirstPass<T> py;
  if (!detail::CheckedMomentsPass(x, px)) {
    return core::Error{"x must be finite (a sample is NaN or infinite, or the sums overflow)"};
  }
  if (!detail::CheckedMomentsPass(y, py)) {
    return core::Error{"y must be finite (a sample is NaN or infinite, or the sums overflow)"};
  }
  if (px.min == px.max || py.min == py.max) return T(0);
  const T mx = detail::MeanOf(px, n);
  const T my = detail::MeanOf(py, n);
  T sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const T dx = x[i] - mx;
    const T dy = y[i] - my;
    sx += dx;
    sy += dy;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
  }
  const T nn = static_cast<T>(n);
  const T cxx = sxx - (sx * sx) / nn;
  const T cyy = syy - (sy * sy) / nn;
  const T cxy = sxy - (sx * sy) / nn;
  if (!(cxx > T(0) && cyy > T(0))) return T(0);
  const T r = cxy / (std::sqrt(cxx) * std::sqrt(cyy));
  if (!std::isfinite(r)) return core::Error{"x, y: the correlation overflowed T"};
  return std::clamp(r, T(-1), T(1));
}

// ---------------------------------------------------------------------------------------------
// Streaming

struct WindowStreamConfig {
  /// Samples per window L, 1 <= L <= kMaxLen (1.7 s of 100 Hz IMU data: 170).
  std::size_t window_length = 170;
  /// Samples from the end of one window to the end of the next, >= 1 (hop < L: windows overlap;
  /// hop > L: the samples between windows are skipped).
  std::size_t hop = 85;
};

/// One channel cut into windows as samples arrive. The first window completes at sample L, then one
/// every `hop` samples. The last L samples live in a mirrored ring (each sample written at slot p
/// and p + L), so the current window is always one contiguous span: Window() costs nothing and
/// holds exactly the samples a batch slice of the recording would, so any descriptor of it equals
/// the batch value bit for bit. Heap-free: 2 * kMaxLen samples in the object, and fixed-width
/// counters (the same layout on the host and the microcontroller).
template <class T, std::size_t kMaxLen>
class WindowStream {
  static_assert(kMaxLen > 0, "WindowStream needs a capacity of at least one sample");
  static_assert(kMaxLen <= std::numeric_limits<std::uint32_t>::max() / 2,
                "WindowStream indexes its 2 * kMaxLen ring with std::uint32_t");

 public:
  static constexpr std::size_t kCapacity = kMaxLen;

  static core::Expected<WindowStream> Make(const WindowStreamConfig& c) {
    if (c.window_length < 1 || c.window_length > kMaxLen) {
      return core::Error{"WindowStreamConfig.window_length must be in 1..kMaxLen"};
    }
    if (c.hop < 1) return core::Error{"WindowStreamConfig.hop must be >= 1"};
    if (c.hop > std::numeric_limits<std::uint32_t>::max()) {
      return core::Error{"WindowStreamConfig.hop must be < 2^32 (the state is 32-bit)"};
    }
    return WindowStream(static_cast<std::uint32_t>(c.window_length), static_cast<std::uint32_t>(c.hop));
  }

  WindowStream() : WindowStream(1, 1) {}

  /// Appends one sample; true when it completes a window (then Window() is that window). O(1).
  bool Step(T x) {
    buf_[pos_] = x;
    buf_[pos_ + length_] = x;
    pos_ = pos_ + 1 == length_ ? 0 : pos_ + 1;
    if (filled_ < length_) ++filled_;
    ++samples_;
    if (--until_window_ != 0) return false;
    until_window_ = hop_;
    ++windows_;
    return true;
  }

  /// Step() over a block, calling on_window(std::span<const T> window) at each completed window.
  template <class OnWindow>
  void StepBlock(std::span<const T> xs, OnWindow&& on_window) {
    for (const T x : xs) {
      if (Step(x)) on_window(Window());
    }
  }

  /// The last min(samples pushed, L) samples, oldest first (the current window once full()).
  [[nodiscard]] std::span<const T> Window() const {
    const std::size_t start = filled_ == length_ ? pos_ : 0;
    return std::span<const T>(buf_.data() + start, filled_);
  }

  /// Copies Window() into out (at least window_length() values); returns the count copied.
  core::Expected<std::size_t> CopyWindow(std::span<T> out) const {
    const std::span<const T> w = Window();
    if (out.size() < w.size()) return core::Error{"out must hold window_length() samples"};
    std::copy(w.begin(), w.end(), out.begin());
    return w.size();
  }

  [[nodiscard]] bool full() const { return filled_ == length_; }
  [[nodiscard]] std::size_t window_length() const { return length_; }
  [[nodiscard]] std::size_t hop() const { return hop_; }
  [[nodiscard]] std::size_t samples_pushed() const { return samples_; }
  [[nodiscard]] std::size_t windows_completed() const { return windows_; }

  void Reset() { *this = WindowStream(length_, hop_); }

 private:
  WindowStream(std::uint32_t length, std::uint32_t hop) : length_(length), hop_(hop), until_window_(length) {}

  std::array<T, 2 * kMaxLen> buf_{};
  // Fixed-width state. Make bounds length_ by kMaxLen (so pos_ + length_ < 2 * kMaxLen fits) and
  // hop_ by 2^32 - 1; pos_, filled_ and until_window_ stay below them. The two counts wrap after
  // 2^32 samples (497 days at 100 Hz), as the core's stream counters do.
  std::uint32_t length_;
  std::uint32_t hop_;
  std::uint32_t pos_ = 0;       // slot of the next sample (and of the oldest once full)
  std::uint32_t filled_ = 0;    // min(samples, L)
  std::uint32_t until_window_;  // samples until the next window completes
  std::uint32_t samples_ = 0;
  std::uint32_t windows_ = 0;
};

struct MultiWindowStreamConfig {
  /// Channels C, 1 <= C <= kMaxChannels (e.g. 6 IMU axes).
  std::size_t channels = 1;
  std::size_t window_length = 170;
  std::size_t hop = 85;
};

/// C channels windowed in lockstep: Step(frame) appends frame[c] to channel c, and all channels
/// complete their windows at the same sample. Channels at different rates (IMU at 100 Hz, wheels at
/// 6.5 Hz) use one stream (or one MultiWindowStream) per rate with window lengths and hops of the
/// same duration; the caller completes a multi-rate window when every rate has completed one.
template <class T, std::size_t kMaxChannels, std::size_t kMaxLen>
class MultiWindowStream {
  static_assert(kMaxChannels > 0, "MultiWindowStream needs at least one channel");
  static_assert(kMaxChannels <= std::numeric_limits<std::uint32_t>::max(), "channels are counted in 32 bits");

 public:
  static core::Expected<MultiWindowStream> Make(const MultiWindowStreamConfig& c) {
    if (c.channels < 1 || c.channels > kMaxChannels) {
      return core::Error{"MultiWindowStreamConfig.channels must be in 1..kMaxChannels"};
    }
    auto one = WindowStream<T, kMaxLen>::Make({.window_length = c.window_length, .hop = c.hop});
    if (!one) {
      if (c.hop < 1) return core::Error{"MultiWindowStreamConfig.hop must be >= 1"};
      if (c.hop > std::numeric_limits<std::uint32_t>::max()) {
        return core::Error{"MultiWindowStreamConfig.hop must be < 2^32 (the state is 32-bit)"};
      }
      return core::Error{"MultiWindowStreamConfig.window_length must be in 1..kMaxLen"};
    }
    MultiWindowStream m;
    m.channels_ = static_cast<std::uint32_t>(c.channels);
    for (std::size_t ch = 0; ch < c.channels; ++ch) m.streams_[ch] = *one;
    return m;
  }

  MultiWindowStream() = default;

  /// Appends one frame (frame.size() == channels(), checked in debug builds); true when it
  /// completes a window on every channel.
  bool Step(std::span<const T> frame) {
    assert(frame.size() == channels_);
    bool done = false;
    for (std::size_t ch = 0; ch < channels_; ++ch) done = streams_[ch].Step(frame[ch]);
    return done;
  }

  /// The current window of one channel (channel < channels()).
  [[nodiscard]] std::span<const T> Window(std::size_t channel) const {
    assert(channel < channels_);
    return streams_[channel].Window();
  }

  [[nodiscard]] bool full() const { return streams_[0].full(); }
  [[nodiscard]] std::size_t channels() const { return channels_; }
  [[nodiscard]] std::size_t window_length() const { return streams_[0].window_length(); }
  [[nodiscard]] std::size_t hop() const { return streams_[0].hop(); }
  [[nodiscard]] std::size_t samples_pushed() const { return streams_[0].samples_pushed(); }
  [[nodiscard]] std::size_t windows_completed() const { return streams_[0].windows_completed(); }

  void Reset() {
    for (std::size_t ch = 0; ch < channels_; ++ch) streams_[ch].Reset();
  }

 private:
  std::array<WindowStream<T, kMaxLen>, kMaxChannels> streams_{};
  std::uint32_t channels_ = 1;
};

}  // namespace underfoot::features
