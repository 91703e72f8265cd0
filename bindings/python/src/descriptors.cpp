// Bindings: underfoot.descriptors (docs/python.md). The descriptor library as numpy functions:
// - the window descriptors of features/window_descriptors.hpp (statistics, Hjorth, spectra, band
//   energies, Pearson correlation) over a signal cut into windows, and their streaming form;
// - the foot-force descriptors (features/foot_force_descriptors.hpp over core::SlidingWindowStats),
//   batch and streaming;
// - the skin descriptors (features/skin_descriptors.hpp), batch and streaming.
//
// Windows follow one convention everywhere: window k of a 1-D signal x is x[k*hop : k*hop + L],
// k = 0 .. (len(x) - L) // hop (a recipe's windows; the streaming classes complete the same ones).
// Errors of the C++ library keep its message, prefixed with the argument and the window they are
// about; every error is a ValueError.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "common.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/features/window_descriptors.hpp"

namespace underfoot::python {
namespace {

using features::WindowStat;
using OptionalSize = std::optional<py::ssize_t>;
using Names = std::optional<std::vector<std::string>>;

// Capacities of the heap-free C++ types the bindings instantiate (their state lives on the heap).
constexpr std::size_t kStreamMaxWindow = 8192;     // WindowStatsStream
constexpr std::size_t kFootForceMaxWindow = 4096;  // foot_force_descriptors, FootForceStream
constexpr std::size_t kSkinStreamMaxCells = 16;    // SkinDescriptorStream (2 arms x 7 cells in the method)
constexpr std::size_t kSkinStreamMaxWindow = 256;  // SkinDescriptorStream (1 s at 250 Hz)
// Largest nfft accepted (the scratch is allocated before the library validates the rest).
constexpr std::size_t kMaxNfft = std::size_t{1} << 24;

std::size_t PositiveSize(py::ssize_t v, const char* name) {
  if (v < 1) throw py::value_error(fmt::format("{} must be >= 1, got {}", name, v));
  return static_cast<std::size_t>(v);
}

std::string ShapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += fmt::format("{}{}", i == 0 ? "" : ", ", a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// ---------------------------------------------------------------------------------------------
// Windows

/// The windows of one call: window k is data[k * hop, k * hop + length).
struct Windows {
  const double* data = nullptr;
  std::size_t count = 0;
  std::size_t length = 0;
  std::size_t hop = 0;
  bool whole = false;  // a 1-D signal taken as one window: the result drops the window axis
  bool rows = false;   // a 2-D array, one window per row

  [[nodiscard]] std::span<const double> operator[](std::size_t k) const { return {data + k * hop, length}; }
};

/// Cuts x (1-D signal, or 2-D windows x samples) as the docstrings describe.
Windows CutWindows(const DoubleArray& x, const char* name, OptionalSize window_length, OptionalSize hop) {
  Windows w;
  w.data = x.data();
  if (x.ndim() == 2) {
    if (window_length || hop) {
      throw py::value_error(fmt::format(
          "window_length, hop: {} is 2-D (one window per row); pass window_length and hop only with a 1-D signal",
          name));
    }
    w.rows = true;
    w.count = static_cast<std::size_t>(x.shape(0));
    w.length = static_cast<std::size_t>(x.shape(1));
    w.hop = w.length;
    return w;
  }
  if (x.ndim() != 1) {
    throw py::value_error(fmt::format(
        "{}: expected a 1-D signal or a 2-D array of windows (windows x samples), got {}-D", name, x.ndim()));
  }
  const auto n = static_cast<std::size_t>(x.shape(0));
  if (!window_length) {
    if (hop)
      throw py::value_error("hop: given without window_length (a 1-D signal without window_length is one window)");
    w.whole = true;
    w.count = 1;
    w.length = n;
    w.hop = n;
    return w;
  }
  w.length = PositiveSize(*window_length, "window_length");
  w.hop = hop ? PositiveSize(*hop, "hop") : w.length;
  if (w.length > n) {
    throw py::value_error(fmt::format("window_length ({}) is longer than {} ({} samples)", w.length, name, n));
  }
  w.count = (n - w.length) / w.hop + 1;
  return w;
}

/// "x, window 3 (samples 384..640): <the library's message>" (the message alone for a whole signal).
[[noreturn]] void Fail(const Windows& w, const char* name, std::size_t k, const core::Error& e) {
  if (w.whole) throw py::value_error(e.message);
  if (w.rows) throw py::value_error(fmt::format("{}, row {}: {}", name, k, e.message));
  throw py::value_error(
      fmt::format("{}, window {} (samples {}..{}): {}", name, k, k * w.hop, k * w.hop + w.length, e.message));
}

/// A per-window result: a float for a whole signal, else a 1-D array of windows.
py::object PerWindow(const Windows& w, std::vector<double>&& v) {
  if (w.whole) return py::float_(v[0]);
  return ToNumpy(std::move(v));
}

/// A per-window row of `width` values: (width,) for a whole signal, else (windows, width).
py::object PerWindowRows(const Windows& w, std::vector<double>&& v, std::size_t width) {
  const auto cols = static_cast<py::ssize_t>(width);
  if (w.whole) return ToNumpy(std::move(v), {cols});
  return ToNumpy(std::move(v), {static_cast<py::ssize_t>(w.count), cols});
}

// ---------------------------------------------------------------------------------------------
// Window statistics

std::string KnownStatNames() {
  std::string s;
  for (const auto n : features::kWindowStatNames) s += fmt::format("{}{}", s.empty() ? "" : ", ", n);
  return s;
}

features::SpectralWindow ParseTaper(const std::string& taper) {
  if (taper == "rectangular") return features::SpectralWindow::kRectangular;
  if (taper == "hann") return features::SpectralWindow::kHann;
  throw py::value_error(fmt::format("taper: expected 'rectangular' or 'hann', got '{}'", taper));
}

/// The spectral configuration of a call, with nfft checked before any scratch is allocated (the rest
/// is the library's own validation, on the first window).
features::SpectralConfig Spectral(double sample_rate_hz, py::ssize_t nfft, const std::string& taper) {
  if (nfft < 0) throw py::value_error(fmt::format("nfft must be 0 (automatic) or a power of two, got {}", nfft));
  const auto n = static_cast<std::size_t>(nfft);
  if (n > kMaxNfft) throw py::value_error(fmt::format("nfft must be at most {}, got {}", kMaxNfft, n));
  return {.sample_rate_hz = sample_rate_hz, .nfft = n, .window = ParseTaper(taper)};
}

std::size_t ScratchFor(const features::SpectralConfig& c, std::size_t length) {
  const std::size_t nfft = features::ResolveNfft(c.nfft, length);
  if (nfft > kMaxNfft) {
    throw py::value_error(
        fmt::format("nfft: a window of {} samples needs nfft = {}, more than the {} the bindings allocate", length,
                    nfft, kMaxNfft));
  }
  return features::SpectralScratchSize(std::max<std::size_t>(nfft, 2));
}

/// Which statistics a call computes.
struct StatsPlan {
  std::vector<WindowStat> which;
  std::vector<std::string> names;
  std::optional<features::SpectralConfig> spectral;  // present when spectral_centroid is asked for
};

StatsPlan MakeStatsPlan(const Names& stats, std::optional<double> sample_rate_hz, py::ssize_t nfft,
                        const std::string& taper) {
  StatsPlan plan;
  if (stats) {
    if (stats->empty()) throw py::value_error("stats must name at least one descriptor");
    for (const auto& s : *stats) {
      const auto parsed = features::ParseWindowStat(s);
      if (!parsed)
        throw py::value_error(fmt::format("stats: unknown descriptor '{}' (known: {})", s, KnownStatNames()));
      plan.which.push_back(*parsed);
    }
  } else {
    for (const WindowStat s : features::kAllWindowStats) {
      if (s != WindowStat::kSpectralCentroid || sample_rate_hz) plan.which.push_back(s);
    }
  }
  for (const WindowStat s : plan.which) plan.names.emplace_back(features::WindowStatName(s));
  const bool centroid =
      std::find(plan.which.begin(), plan.which.end(), WindowStat::kSpectralCentroid) != plan.which.end();
  if (centroid) {
    if (!sample_rate_hz) throw py::value_error("stats: spectral_centroid needs sample_rate_hz");
    plan.spectral = Spectral(*sample_rate_hz, nfft, taper);
  }
  return plan;
}

/// Computes plan.which over every window (GIL released): windows x which.size() values. Without
/// spectral_centroid, all windows in one call of the library (ComputeWindowStatsOfWindows, which
/// computes several windows side by side); with it, window by window with one FFT scratch.
std::vector<double> ComputeStats(const Windows& w, const char* name, const StatsPlan& plan) {
  const std::size_t s = plan.which.size();
  std::vector<double> out(w.count * s);
  if (!plan.spectral) {
    const std::span<const double> x(w.data, w.count == 0 ? 0 : (w.count - 1) * w.hop + w.length);
    const features::WindowGrid grid{.length = w.length, .hop = w.hop, .count = w.count};
    std::size_t failed = 0;
    py::gil_scoped_release release;
    const auto r = features::ComputeWindowStatsOfWindows<double>(x, grid, plan.which, out, &failed);
    if (!r) Fail(w, name, failed, r.error());
    return out;
  }
  std::vector<features::Complex<double>> scratch(ScratchFor(*plan.spectral, w.length));
  py::gil_scoped_release release;
  for (std::size_t k = 0; k < w.count; ++k) {
    const std::span<double> row(out.data() + k * s, s);
    const auto r = plan.spectral ? features::ComputeWindowStats<double>(w[k], plan.which, row, *plan.spectral, scratch)
                                 : features::ComputeWindowStats<double>(w[k], plan.which, row);
    if (!r) Fail(w, name, k, r.error());
  }
  return out;
}

struct ScalarStat {
  const char* name;
  WindowStat stat;
  const char* doc;
};

// The per-window statistics that need nothing but the samples, with their definitions
// (docs/descriptors.md). The windowing text is appended to each.
constexpr std::array<ScalarStat, 13> kScalarStats = {{
    {"mean", WindowStat::kMean, "Mean 1/n sum x_i (np.mean); exactly x_0 for a constant window."},
    {"std", WindowStat::kStd, "Population standard deviation sqrt(m2), ddof = 0 (np.std)."},
    {"min", WindowStat::kMin, "Smallest sample of each window (np.min)."},
    {"max", WindowStat::kMax, "Largest sample of each window (np.max)."},
    {"rms", WindowStat::kRms, "Root mean square sqrt(1/n sum x_i^2), no mean removal."},
    {"mav", WindowStat::kMav, "Mean absolute value 1/n sum |x_i| (Hudgins 1993)."},
    {"waveform_length", WindowStat::kWaveformLength,
     "Waveform length sum_{i>=1} |x_i - x_{i-1}| (Hudgins 1993); windows of at least 2 samples."},
    {"skewness", WindowStat::kSkewness,
     "Skewness m3 / m2^1.5 (scipy.stats.skew, bias=True); 0 for a constant window (scipy: NaN)."},
    {"kurtosis", WindowStat::kKurtosis,
     "Excess kurtosis m4 / m2^2 - 3 (scipy.stats.kurtosis, fisher=True, bias=True); 0 for a constant window."},
    {"zero_crossing_rate", WindowStat::kZeroCrossingRate,
     "Sign changes of x - mean between consecutive samples, divided by n - 1 (a sample exactly at the mean is no "
     "crossing); windows of at least 2 samples."},
    {"hjorth_activity", WindowStat::kHjorthActivity, "Hjorth (1970) activity var(x) (population variance)."},
    {"hjorth_mobility", WindowStat::kHjorthMobility,
     "Hjorth (1970) mobility sqrt(var(dx) / var(x)), dx = np.diff(x); 0 when var(x) = 0; windows of at least 2 "
     "samples."},
    {"hjorth_complexity", WindowStat::kHjorthComplexity,
     "Hjorth (1970) complexity mobility(dx) / mobility(x); 0 when a variance it divides by is 0; windows of at least "
     "3 samples."},
}};

constexpr const char* kWindowingDoc =
    "\n\nx: float64 signal. With a 1-D x and window_length L (samples), hop H (samples, default L): one value per "
    "window x[k*H : k*H+L], k = 0..(len(x)-L)//H, as a 1-D float64 array. With a 1-D x and no window_length: the "
    "whole x is one window and the result is a float. With a 2-D x (windows x samples): one value per row. Raises "
    "ValueError for non-finite samples, a window too short for the statistic or longer than x, and bad shapes.";

// ---------------------------------------------------------------------------------------------
// Streaming window statistics

class PyWindowStatsStream {
  using Stream = features::WindowStream<double, kStreamMaxWindow>;

 public:
  PyWindowStatsStream(py::ssize_t window_length, OptionalSize hop, const Names& stats,
                      std::optional<double> sample_rate_hz, py::ssize_t nfft, const std::string& taper)
      : plan_(MakeStatsPlan(stats, sample_rate_hz, nfft, taper)) {
    const std::size_t length = PositiveSize(window_length, "window_length");
    const std::size_t h = hop ? PositiveSize(*hop, "hop") : length;
    auto made = Stream::Make({.window_length = length, .hop = h});
    if (!made) {
      throw py::value_error(fmt::format("window_length: {} (kMaxLen = {} in the Python bindings), got {}",
                                        made.error().message, kStreamMaxWindow, length));
    }
    stream_ = std::make_unique<Stream>(*made);
    if (plan_.spectral) scratch_.resize(ScratchFor(*plan_.spectral, length));
    row_.resize(plan_.which.size());
  }

  py::object Push(double x) {
    if (!std::isfinite(x)) throw py::value_error(fmt::format("x is not finite ({}); the sample was not pushed", x));
    if (!stream_->Step(x)) return py::none();
    Compute(stream_->Window(), row_);
    return ToNumpy(std::vector<double>(row_));
  }

  py::array_t<double> PushMany(const DoubleArray& xs) {
    const auto v = Vector(xs, "x");
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) {
        throw py::value_error(
            fmt::format("x: sample {} of the block is not finite ({}); nothing of the block was pushed", i, v[i]));
      }
    }
    const std::size_t s = plan_.which.size();
    std::vector<double> out;
    {
      py::gil_scoped_release release;
      out.reserve((v.size() / stream_->hop() + 1) * s);
      stream_->StepBlock(v, [&](std::span<const double> window) {
        Compute(window, row_);
        out.insert(out.end(), row_.begin(), row_.end());
      });
    }
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(out.size() / s), static_cast<py::ssize_t>(s)});
  }

  void Reset() { stream_->Reset(); }
  [[nodiscard]] py::array_t<double> Window() const {
    const auto w = stream_->Window();
    return ToNumpy(std::vector<double>(w.begin(), w.end()));
  }
  [[nodiscard]] const Stream& stream() const { return *stream_; }
  [[nodiscard]] const std::vector<std::string>& names() const { return plan_.names; }

 private:
  void Compute(std::span<const double> window, std::vector<double>& row) {
    const auto r = plan_.spectral
                       ? features::ComputeWindowStats<double>(window, plan_.which, row, *plan_.spectral, scratch_)
                       : features::ComputeWindowStats<double>(window, plan_.which, row);
    if (!r) {
      const std::size_t k = stream_->windows_completed() - 1;
      const std::size_t end = stream_->samples_pushed();
      throw py::value_error(
          fmt::format("window {} (samples {}..{} of the stream): {}", k, end - window.size(), end, r.error().message));
    }
  }

  StatsPlan plan_;
  std::unique_ptr<Stream> stream_;
  std::vector<features::Complex<double>> scratch_;
  std::vector<double> row_;
};

// ---------------------------------------------------------------------------------------------
// Foot-force descriptors

using FloatWindow = core::SlidingWindowStats<kFootForceMaxWindow, double>;
using IntegerWindow = core::SlidingWindowStats<kFootForceMaxWindow, std::int32_t>;

std::string KnownFootForceNames() {
  std::string s;
  for (std::size_t i = 0; i < features::kNumDescriptors; ++i) {
    s += fmt::format("{}{}", i == 0 ? "" : ", ", features::DescriptorName(static_cast<features::Descriptor>(i)));
  }
  return s;
}

features::Descriptor ParseFootForceDescriptor(const std::string& name, const char* arg) {
  const auto d = features::DescriptorFromName(name);
  if (!d)
    throw py::value_error(
        fmt::format("{}: unknown foot-force descriptor '{}' (known: {})", arg, name, KnownFootForceNames()));
  return *d;
}

std::vector<features::Descriptor> ParseFootForceDescriptors(const Names& names) {
  if (!names) return {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()};
  if (names->empty()) throw py::value_error("descriptors must name at least one foot-force descriptor");
  std::vector<features::Descriptor> out;
  for (const auto& n : *names) out.push_back(ParseFootForceDescriptor(n, "descriptors"));
  return out;
}

template <class Window>
std::unique_ptr<Window> MakeSlidingWindow(py::ssize_t window_length) {
  if (window_length < 1) throw py::value_error(fmt::format("window_length must be >= 1, got {}", window_length));
  auto made = Window::Make({.window_length = static_cast<std::size_t>(window_length)});
  if (!made) {
    throw py::value_error(fmt::format("window_length: {} (kMaxWindow = {} in the Python bindings), got {}",
                                      made.error().message, Window::kCapacity, window_length));
  }
  return std::make_unique<Window>(*made);
}

/// Any array-like as a numpy array (as np.asarray); refuses what numpy cannot make numeric.
py::array AsArray(const py::object& obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a) {
    throw py::value_error(fmt::format("{}: expected an array-like of numbers", name));
  }
  const char kind = a.dtype().kind();
  if (kind != 'b' && kind != 'i' && kind != 'u' && kind != 'f') {
    throw py::value_error(fmt::format("{}: expected real numbers, got numpy dtype kind '{}'", name, kind));
  }
  return a;
}

/// Largest |x| of the exact integer path for window length n: |x| < 2^31 and n x^2 < 2^63, so that
/// the 64-bit window sums cannot overflow (core/sliding_window_stats.hpp).
std::int64_t IntegerLimit(std::size_t n) {
  const std::uint64_t q = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()) / n;
  auto l = static_cast<std::uint64_t>(std::sqrt(static_cast<double>(q)));
  while (l * l > q) --l;
  while ((l + 1) * (l + 1) <= q) ++l;
  return static_cast<std::int64_t>(std::min<std::uint64_t>(l, std::numeric_limits<std::int32_t>::max()));
}

[[noreturn]] void FailIntegerRange(const std::string& what, double v, std::size_t n) {
  throw py::value_error(
      fmt::format("{} ({}) is outside +-{}, the range of the exact integer path for window_length {} (|x| < 2^31 and "
                  "window_length * x^2 < 2^63)",
                  what, v, IntegerLimit(n), n));
}

/// One sample for the integer path (a whole number within IntegerLimit); `what` names it in errors.
template <class What>
std::int32_t IntegerSample(double v, std::int64_t limit, std::size_t n, What&& what) {
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) <= static_cast<double>(limit))
    return static_cast<std::int32_t>(v);
  if (!std::isfinite(v)) throw py::value_error(fmt::format("{} is not finite ({})", what(), v));
  if (v != std::floor(v)) throw py::value_error(fmt::format("{} ({}) is not a whole number (integer=True)", what(), v));
  FailIntegerRange(what(), v, n);
}

/// x as int32 ADC counts for the exact path: integer dtypes as they are, floats if whole numbers.
std::vector<std::int32_t> IntegerSamples(const py::array& x, std::size_t window_length) {
  const std::int64_t limit = IntegerLimit(window_length);
  const char kind = x.dtype().kind();
  std::vector<std::int32_t> out;
  const auto name = [](std::size_t i) { return fmt::format("x: sample {}", i); };
  if (kind == 'u') {
    const auto a = Array<std::uint64_t>::ensure(x);
    const auto v = Vector(a, "x");
    out.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] > static_cast<std::uint64_t>(limit)) FailIntegerRange(name(i), static_cast<double>(v[i]), window_length);
      out[i] = static_cast<std::int32_t>(v[i]);
    }
  } else if (kind == 'i' || kind == 'b') {
    const auto a = Array<std::int64_t>::ensure(x);
    const auto v = Vector(a, "x");
    out.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] > limit || v[i] < -limit) FailIntegerRange(name(i), static_cast<double>(v[i]), window_length);
      out[i] = static_cast<std::int32_t>(v[i]);
    }
  } else {
    const auto a = DoubleArray::ensure(x);
    if (!a) throw py::value_error("x: expected a numeric 1-D array");
    const auto v = Vector(a, "x");
    out.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
      out[i] = IntegerSample(v[i], limit, window_length, [&] { return name(i); });
  }
  return out;
}

/// Largest |x| of the float64 path for window length n: the window sum of squares stays finite.
double FloatLimit(std::size_t n) {
  return std::sqrt(std::numeric_limits<double>::max() / static_cast<double>(n)) / 2.0;
}

/// Checks the samples of the float64 foot-force path: finite, and small enough for the window sums.
void CheckFloatSamples(std::span<const double> v, std::size_t window_length, const char* name) {
  const double limit = FloatLimit(window_length);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) throw py::value_error(fmt::format("{}: sample {} is not finite ({})", name, i, v[i]));
    if (std::fabs(v[i]) > limit) {
      throw py::value_error(fmt::format(
          "{}: sample {} ({}) is too large for the float64 window sums (|x| <= {:.3g} for window_length {})", name, i,
          v[i], limit, window_length));
    }
  }
}

/// The descriptors after every sample (hop absent: the stream's descriptor curve, len(x) rows, the
/// first window_length - 1 over the filling window) or at the end of each full window every hop
/// samples (rows (len(x) - L) // hop + 1, the windows of window_stats). GIL released by the caller.
template <class Window>
// hop 0: one row per sample (the filling window included); otherwise full windows every `hop` samples.
std::vector<double> FootForceRows(Window& w, std::span<const typename Window::SampleType> x, std::size_t hop,
                                  std::span<const features::Descriptor> which) {
  const std::size_t d = which.size();
  const std::size_t length = w.window_length();
  const std::size_t rows = hop != 0 ? (x.size() - length) / hop + 1 : x.size();
  std::vector<double> out(rows * d);
  double* o = out.data();
  std::size_t until = hop != 0 ? length : 1;
  const std::size_t every = hop != 0 ? hop : 1;
  w.StepBlock(x, [&](const typename Window::Sums& s) {
    if (--until != 0) return;
    until = every;
    for (std::size_t j = 0; j < d; ++j) *o++ = features::ComputeDescriptor(s, which[j]);
  });
  return out;
}

py::array_t<double> FootForceDescriptors(const py::object& signal, py::ssize_t window_length, OptionalSize hop,
                                         const Names& names, std::optional<bool> integer) {
  const auto which = ParseFootForceDescriptors(names);
  const py::array x = AsArray(signal, "x");
  if (x.ndim() != 1) throw py::value_error(fmt::format("x: expected a 1-D signal, got {}-D", x.ndim()));
  const auto n = static_cast<std::size_t>(x.shape(0));
  const std::size_t length = PositiveSize(window_length, "window_length");
  if (length > n) throw py::value_error(fmt::format("window_length ({}) is longer than x ({} samples)", length, n));
  // 0 = no hop (a plain size: GCC 12 -O3 warns maybe-uninitialized about an optional here).
  const std::size_t h = hop ? PositiveSize(*hop, "hop") : 0;
  const char kind = x.dtype().kind();
  const bool exact = integer.value_or(kind == 'i' || kind == 'u' || kind == 'b');
  std::vector<double> out;
  if (exact) {
    const auto samples = IntegerSamples(x, length);
    auto w = MakeSlidingWindow<IntegerWindow>(window_length);
    py::gil_scoped_release release;
    out = FootForceRows<IntegerWindow>(*w, samples, h, which);
  } else {
    const auto a = DoubleArray::ensure(x);
    if (!a) throw py::value_error("x: expected a numeric 1-D array");
    const auto v = Vector(a, "x");
    CheckFloatSamples(v, length, "x");
    auto w = MakeSlidingWindow<FloatWindow>(window_length);
    py::gil_scoped_release release;
    out = FootForceRows<FloatWindow>(*w, v, h, which);
  }
  const std::size_t d = which.size();
  return ToNumpy(std::move(out), {static_cast<py::ssize_t>(out.size() / d), static_cast<py::ssize_t>(d)});
}

class PyFootForceStream {
 public:
  PyFootForceStream(py::ssize_t window_length, const Names& names, bool integer)
      : which_(ParseFootForceDescriptors(names)) {
    if (integer) {
      window_ = MakeSlidingWindow<IntegerWindow>(window_length);
      limit_ = IntegerLimit(static_cast<std::size_t>(window_length));
    } else {
      window_ = MakeSlidingWindow<FloatWindow>(window_length);
    }
  }

  py::array_t<double> Push(double x) {
    std::visit(
        [&](auto& w) {
          using W = std::decay_t<decltype(*w)>;
          if constexpr (std::is_same_v<W, IntegerWindow>) {
            w->Step(IntegerSample(x, limit_, w->window_length(), [] { return std::string("x"); }));
          } else {
            if (!std::isfinite(x)) throw py::value_error(fmt::format("x is not finite ({})", x));
            if (std::fabs(x) > FloatLimit(w->window_length())) {
              throw py::value_error(
                  fmt::format("x ({}) is too large for the float64 window sums (|x| <= {:.3g} for window_length {})", x,
                              FloatLimit(w->window_length()), w->window_length()));
            }
            w->Step(x);
          }
        },
        window_);
    return Values();
  }

  py::array_t<double> PushMany(const py::object& block) {
    const py::array xs = AsArray(block, "x");
    if (xs.ndim() != 1) throw py::value_error(fmt::format("x: expected a 1-D array, got {}-D", xs.ndim()));
    std::vector<double> out;
    std::visit(
        [&](auto& w) {
          using W = std::decay_t<decltype(*w)>;
          if constexpr (std::is_same_v<W, IntegerWindow>) {
            const auto samples = IntegerSamples(xs, w->window_length());
            py::gil_scoped_release release;
            out = FootForceRows<W>(*w, samples, 0, which_);
          } else {
            const auto a = DoubleArray::ensure(xs);
            if (!a) throw py::value_error("x: expected a numeric 1-D array");
            const auto v = Vector(a, "x");
            CheckFloatSamples(v, w->window_length(), "x");
            py::gil_scoped_release release;
            out = FootForceRows<W>(*w, v, 0, which_);
          }
        },
        window_);
    const std::size_t d = which_.size();
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(out.size() / d), static_cast<py::ssize_t>(d)});
  }

  [[nodiscard]] py::array_t<double> Values() const {
    std::vector<double> v(which_.size());
    std::visit(
        [&](const auto& w) {
          for (std::size_t j = 0; j < which_.size(); ++j) v[j] = features::ComputeDescriptor(*w, which_[j]);
        },
        window_);
    return ToNumpy(std::move(v));
  }

  void Reset() {
    std::visit([](auto& w) { w->Reset(); }, window_);
  }
  [[nodiscard]] std::size_t Count() const {
    return std::visit([](const auto& w) { return w->count(); }, window_);
  }
  [[nodiscard]] std::size_t WindowLength() const {
    return std::visit([](const auto& w) { return w->window_length(); }, window_);
  }
  [[nodiscard]] bool Integer() const { return std::holds_alternative<std::unique_ptr<IntegerWindow>>(window_); }
  [[nodiscard]] py::array_t<double> WindowSamples() const {
    return std::visit(
        [](const auto& w) {
          std::vector<double> v(w->count());
          for (std::size_t i = 0; i < v.size(); ++i) v[i] = w->Sample(i);
          return ToNumpy(std::move(v));
        },
        window_);
  }
  [[nodiscard]] std::vector<std::string> Names() const {
    std::vector<std::string> out;
    for (const auto d : which_) out.emplace_back(features::DescriptorName(d));
    return out;
  }

 private:
  std::vector<features::Descriptor> which_;
  std::variant<std::unique_ptr<FloatWindow>, std::unique_ptr<IntegerWindow>> window_;
  std::int64_t limit_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Skin descriptors

features::SkinLayout MakeSkinLayout(py::ssize_t arms, py::ssize_t cells_per_arm) {
  if (arms < 1) throw py::value_error(fmt::format("arms: SkinLayout.arms must be >= 1, got {}", arms));
  if (cells_per_arm < 1) {
    throw py::value_error(fmt::format("cells_per_arm: SkinLayout.cells_per_arm must be >= 1, got {}", cells_per_arm));
  }
  const features::SkinLayout layout{static_cast<std::size_t>(arms), static_cast<std::size_t>(cells_per_arm)};
  if (auto ok = features::detail::ValidateSkinLayout(layout); !ok) {
    throw py::value_error(fmt::format("arms, cells_per_arm: {} (kMaxSkinCells = {}), got {} x {}", ok.error().message,
                                      features::kMaxSkinCells, arms, cells_per_arm));
  }
  return layout;
}

constexpr std::array<const char*, 3> kAxisNames = {"x", "y", "z"};
constexpr std::array<const char*, 3> kPairNames = {"xy", "xz", "yz"};
constexpr std::array<const char*, features::kSkinParts> kSkinPartNames = {"activity", "mobility", "complexity",
                                                                          "correlation"};

std::string ChannelText(const features::SkinLayout& layout, std::size_t ch) {
  const std::size_t cell = ch / 3;
  return fmt::format("channel {} (arm {}, cell {}, axis {})", ch, cell / layout.cells_per_arm,
                     cell % layout.cells_per_arm, kAxisNames[ch % 3]);
}

std::size_t SkinArms(py::ssize_t arms) {
  if (arms < 1 || static_cast<std::size_t>(arms) > features::kMaxSkinCells) {
    throw py::value_error(fmt::format("arms must be in 1..{} (kMaxSkinCells), got {}", features::kMaxSkinCells, arms));
  }
  return static_cast<std::size_t>(arms);
}

std::vector<std::string> SkinNames(py::ssize_t arms_arg) {
  const std::size_t arms = SkinArms(arms_arg);
  std::vector<std::string> out;
  for (std::size_t p = 0; p < features::kSkinParts; ++p) {
    for (std::size_t r = 0; r < arms; ++r) {
      for (std::size_t v = 0; v < features::kSkinValuesPerPartPerArm; ++v) {
        out.push_back(fmt::format("{}.arm{}.{}", kSkinPartNames[p], r, p == 3 ? kPairNames[v] : kAxisNames[v]));
      }
    }
  }
  return out;
}

std::uint8_t ParseSkinParts(const std::string& set) {
  std::uint8_t parts = 0;
  std::size_t begin = 0;
  while (begin <= set.size()) {
    const std::size_t end = std::min(set.find('+', begin), set.size());
    const std::string_view part = std::string_view(set).substr(begin, end - begin);
    std::size_t p = 0;
    while (p < features::kSkinParts && part != kSkinPartNames[p]) ++p;
    if (p == features::kSkinParts) {
      throw py::value_error(
          fmt::format("descriptor_set: unknown part '{}' in '{}' (parts: activity, mobility, complexity, correlation, "
                      "joined by '+')",
                      part, set));
    }
    parts = static_cast<std::uint8_t>(parts | (1U << p));
    begin = end + 1;
  }
  return parts;
}

py::object SkinDescriptors(const DoubleArray& record, py::ssize_t arms, py::ssize_t cells_per_arm,
                           OptionalSize window_length, OptionalSize hop) {
  const features::SkinLayout layout = MakeSkinLayout(arms, cells_per_arm);
  const std::size_t channels = layout.Channels();
  if (record.ndim() == 3) {
    if (static_cast<std::size_t>(record.shape(0)) != layout.Cells() || record.shape(1) != 3) {
      throw py::value_error(
          fmt::format("record: expected (cells, 3, samples) with cells = arms * cells_per_arm = {}, got {}",
                      layout.Cells(), ShapeText(record)));
    }
  } else if (record.ndim() == 2) {
    if (static_cast<std::size_t>(record.shape(0)) != channels) {
      throw py::value_error(fmt::format(
          "record: channels must hold arms * cells_per_arm * 3 spans: expected {} rows (channels x samples), got {}",
          channels, ShapeText(record)));
    }
  } else {
    throw py::value_error(fmt::format(
        "record: expected a 2-D (channels x samples) or 3-D (cells x 3 x samples) array, got {}-D", record.ndim()));
  }
  const auto n = static_cast<std::size_t>(record.shape(record.ndim() - 1));
  const double* data = record.data();
  for (std::size_t ch = 0; ch < channels; ++ch) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(data[ch * n + i])) {
        throw py::value_error(
            fmt::format("record, {}, sample {}: not finite ({})", ChannelText(layout, ch), i, data[ch * n + i]));
      }
    }
  }
  std::size_t length = n;
  std::size_t step = n;
  std::size_t count = 1;
  if (window_length) {
    length = PositiveSize(*window_length, "window_length");
    step = hop ? PositiveSize(*hop, "hop") : length;
    if (length > n)
      throw py::value_error(fmt::format("window_length ({}) is longer than record ({} samples)", length, n));
    count = (n - length) / step + 1;
  } else if (hop) {
    throw py::value_error("hop: given without window_length (a record without window_length is one window)");
  }
  const std::size_t width = features::SkinDescriptorLength(layout.arms);
  std::vector<double> out(count * width);
  {
    py::gil_scoped_release release;
    std::array<std::span<const double>, features::kMaxSkinCells * 3> spans{};
    for (std::size_t k = 0; k < count; ++k) {
      for (std::size_t ch = 0; ch < channels; ++ch) spans[ch] = {data + ch * n + k * step, length};
      const auto r =
          features::ComputeSkinDescriptors<double>(std::span<const std::span<const double>>(spans.data(), channels),
                                                   layout, std::span<double>(out.data() + k * width, width));
      if (!r) {
        if (!window_length) throw py::value_error(fmt::format("record: {}", r.error().message));
        throw py::value_error(
            fmt::format("record, window {} (samples {}..{}): {}", k, k * step, k * step + length, r.error().message));
      }
    }
  }
  if (!window_length) return ToNumpy(std::move(out), {static_cast<py::ssize_t>(width)});
  return ToNumpy(std::move(out), {static_cast<py::ssize_t>(count), static_cast<py::ssize_t>(width)});
}

py::array_t<double> SelectSkin(const DoubleArray& values, py::ssize_t arms, const std::string& descriptor_set) {
  const std::size_t r = SkinArms(arms);
  const std::uint8_t parts = ParseSkinParts(descriptor_set);
  const std::size_t full = features::SkinDescriptorLength(r);
  const std::size_t width = features::SkinSelectionLength(parts, r);
  if (values.ndim() != 1 && values.ndim() != 2) {
    throw py::value_error(fmt::format("values: expected a 1-D descriptor vector or a 2-D array (rows x {}), got {}-D",
                                      full, values.ndim()));
  }
  const std::size_t rows = values.ndim() == 2 ? static_cast<std::size_t>(values.shape(0)) : 1;
  const auto cols = static_cast<std::size_t>(values.shape(values.ndim() - 1));
  if (cols != full) {
    throw py::value_error(
        fmt::format("values: full must hold SkinDescriptorLength(arms) values: {} for {} arms, got shape {}", full, r,
                    ShapeText(values)));
  }
  std::vector<double> out(rows * width);
  for (std::size_t k = 0; k < rows; ++k) {
    const auto res = features::SelectSkinDescriptors<double>(std::span<const double>(values.data() + k * full, full), r,
                                                             parts, std::span<double>(out.data() + k * width, width));
    if (!res) throw py::value_error(fmt::format("values: {}", res.error().message));
  }
  if (values.ndim() == 1) return ToNumpy(std::move(out));
  return ToNumpy(std::move(out), {static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(width)});
}

class PySkinDescriptorStream {
  using Stream = features::SkinDescriptorStream<double, kSkinStreamMaxCells, kSkinStreamMaxWindow>;

 public:
  PySkinDescriptorStream(py::ssize_t arms, py::ssize_t cells_per_arm, py::ssize_t window_length, OptionalSize hop)
      : layout_(MakeSkinLayout(arms, cells_per_arm)),
        length_(PositiveSize(window_length, "window_length")),
        hop_(hop ? PositiveSize(*hop, "hop") : length_) {
    if (layout_.Cells() > kSkinStreamMaxCells) {
      throw py::value_error(fmt::format("arms, cells_per_arm: at most {} cells in a SkinDescriptorStream, got {} x {}",
                                        kSkinStreamMaxCells, arms, cells_per_arm));
    }
    stream_ = std::make_unique<Stream>();
    Remake();
  }

  py::object Push(const DoubleArray& frame) {
    const auto f = Vector(frame, "frame");
    CheckFrame(f, "frame");
    const auto r = stream_->Step(f);
    if (!r) Fail(r.error());
    if (!*r) return py::none();
    const auto d = stream_->Descriptors();
    return ToNumpy(std::vector<double>(d.begin(), d.end()));
  }

  py::array_t<double> PushMany(const DoubleArray& frames) {
    const std::size_t channels = layout_.Channels();
    if (frames.ndim() != 2 || static_cast<std::size_t>(frames.shape(1)) != channels) {
      throw py::value_error(
          fmt::format("frames: expected (samples x {}) frames (arms * cells_per_arm * 3 channels), got {}", channels,
                      ShapeText(frames)));
    }
    const MatrixView m = Matrix(frames, "frames");
    for (std::size_t i = 0; i < m.rows; ++i) CheckFrame(m.Row(i), fmt::format("frames, row {}", i).c_str());
    const std::size_t width = features::SkinDescriptorLength(layout_.arms);
    std::vector<double> out;
    {
      py::gil_scoped_release release;
      for (std::size_t i = 0; i < m.rows; ++i) {
        const auto r = stream_->Step(m.Row(i));
        if (!r) Fail(r.error());
        if (*r) {
          const auto d = stream_->Descriptors();
          out.insert(out.end(), d.begin(), d.end());
        }
      }
    }
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(out.size() / width), static_cast<py::ssize_t>(width)});
  }

  void Remake() {
    auto made = Stream::Make({.layout = layout_, .window_length = length_, .hop = hop_});
    if (!made) {
      throw py::value_error(fmt::format("window_length, hop: {} (kMaxLen = {} in the Python bindings), got {}, {}",
                                        made.error().message, kSkinStreamMaxWindow, length_, hop_));
    }
    *stream_ = *made;
  }
  [[nodiscard]] std::size_t WindowsCompleted() const { return stream_->windows_completed(); }
  [[nodiscard]] const features::SkinLayout& layout() const { return layout_; }
  [[nodiscard]] std::size_t window_length() const { return length_; }
  [[nodiscard]] std::size_t hop() const { return hop_; }

 private:
  void CheckFrame(std::span<const double> f, const char* name) const {
    if (f.size() != layout_.Channels()) {
      throw py::value_error(fmt::format("{}: frame must hold arms * cells_per_arm * 3 values: {}, got {}", name,
                                        layout_.Channels(), f.size()));
    }
    for (std::size_t ch = 0; ch < f.size(); ++ch) {
      if (!std::isfinite(f[ch]))
        throw py::value_error(fmt::format("{}, {}: not finite ({})", name, ChannelText(layout_, ch), f[ch]));
    }
  }
  [[noreturn]] void Fail(const core::Error& e) const {
    throw py::value_error(fmt::format("window {}: {}", stream_->windows_completed(), e.message));
  }

  features::SkinLayout layout_;
  std::size_t length_;
  std::size_t hop_;
  std::unique_ptr<Stream> stream_;
};

// ---------------------------------------------------------------------------------------------
// Registration

void RegisterWindowDescriptors(py::module_& d) {
  d.attr("window_stat_names") = py::tuple(py::cast([] {
    std::vector<std::string> v(features::kWindowStatNames.begin(), features::kWindowStatNames.end());
    return v;
  }()));

  for (const ScalarStat& s : kScalarStats) {
    const WindowStat stat = s.stat;
    d.def(
        s.name,
        [stat](const DoubleArray& x, OptionalSize window_length, OptionalSize hop) {
          const Windows w = CutWindows(x, "x", window_length, hop);
          StatsPlan plan;
          plan.which = {stat};
          return PerWindow(w, ComputeStats(w, "x", plan));
        },
        py::arg("x"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(),
        (std::string(s.doc) + kWindowingDoc).c_str());
  }

  d.def(
      "spectral_centroid",
      [](const DoubleArray& x, OptionalSize window_length, OptionalSize hop, double sample_rate_hz, py::ssize_t nfft,
         const std::string& taper) {
        const Windows w = CutWindows(x, "x", window_length, hop);
        StatsPlan plan;
        plan.which = {WindowStat::kSpectralCentroid};
        plan.spectral = Spectral(sample_rate_hz, nfft, taper);
        return PerWindow(w, ComputeStats(w, "x", plan));
      },
      py::arg("x"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(), py::kw_only(),
      py::arg("sample_rate_hz"), py::arg("nfft") = 0, py::arg("taper") = "rectangular",
      (std::string("Spectral centroid sum f_k P_k / sum P_k in Hz over the one-sided power spectrum P of each window "
                   "(see power_spectrum; sample_rate_hz in Hz, nfft a power of two >= window length or 0 for the "
                   "smallest, taper 'rectangular' or 'hann'); 0 for a window without power.") +
       kWindowingDoc)
          .c_str());

  d.def(
      "power_spectrum",
      [](const DoubleArray& x, OptionalSize window_length, OptionalSize hop, py::ssize_t nfft,
         const std::string& taper) {
        const Windows w = CutWindows(x, "x", window_length, hop);
        const features::SpectralConfig config = Spectral(1.0, nfft, taper);
        std::vector<features::Complex<double>> scratch(ScratchFor(config, w.length));
        const std::size_t bins = features::NumSpectrumBins(features::ResolveNfft(config.nfft, w.length));
        std::vector<double> out(w.count * bins);
        {
          py::gil_scoped_release release;
          for (std::size_t k = 0; k < w.count; ++k) {
            const auto r =
                features::PowerSpectrum<double>(w[k], config, std::span<double>(out.data() + k * bins, bins), scratch);
            if (!r) Fail(w, "x", k, r.error());
          }
        }
        return PerWindowRows(w, std::move(out), bins);
      },
      py::arg("x"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(), py::kw_only(),
      py::arg("nfft") = 0, py::arg("taper") = "rectangular",
      "One-sided power spectrum P_k = |X_k|^2 / n, k = 0..nfft/2, of each window: mean removed, tapered "
      "('rectangular' or the periodic 'hann' of scipy.signal.get_window), zero-padded to nfft (a power of two >= the "
      "window length; 0 picks the smallest). Not a density (no 1/fs, inner bins not doubled): (signal unit)^2. Bin k "
      "is at k * fs / nfft Hz (spectrum_frequencies). A constant window gives zeros.\n\nx: a 1-D signal cut by "
      "window_length and hop (samples, hop defaults to window_length) -> (windows, nfft/2+1); a 1-D x without "
      "window_length -> (nfft/2+1,); a 2-D x (windows x samples) -> one spectrum per row.");

  d.def(
      "spectrum_frequencies",
      [](py::ssize_t window_length, double sample_rate_hz, py::ssize_t nfft) {
        const std::size_t length = PositiveSize(window_length, "window_length");
        const features::SpectralConfig c = Spectral(sample_rate_hz, nfft, "rectangular");
        if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0.0)) {
          throw py::value_error("sample_rate_hz: SpectralConfig.sample_rate_hz must be finite and > 0");
        }
        const std::size_t n = features::ResolveNfft(c.nfft, length);
        if (!features::IsPowerOfTwo(n) || n < length || n < 2) {
          throw py::value_error(
              fmt::format("nfft: SpectralConfig.nfft must be a power of two >= max(window length, 2), got {}", n));
        }
        std::vector<double> f(features::NumSpectrumBins(n));
        for (std::size_t k = 0; k < f.size(); ++k)
          f[k] = (static_cast<double>(k) * sample_rate_hz) / static_cast<double>(n);
        return ToNumpy(std::move(f));
      },
      py::arg("window_length"), py::arg("sample_rate_hz"), py::arg("nfft") = 0,
      "Frequencies in Hz of the bins of power_spectrum for windows of window_length samples: f_k = k * "
      "sample_rate_hz / nfft, k = 0..nfft/2 (nfft = 0 resolves as in power_spectrum).");

  d.def(
      "band_energies",
      [](const DoubleArray& x, OptionalSize window_length, OptionalSize hop, double sample_rate_hz,
         const DoubleArray& bands, py::ssize_t nfft, const std::string& taper) {
        const Windows w = CutWindows(x, "x", window_length, hop);
        if (bands.ndim() != 2 || bands.shape(1) != 2 || bands.shape(0) < 1) {
          throw py::value_error(fmt::format(
              "bands: expected a non-empty sequence of (lo_hz, hi_hz) pairs, got shape {}", ShapeText(bands)));
        }
        std::vector<features::FrequencyBand> fb(static_cast<std::size_t>(bands.shape(0)));
        for (std::size_t b = 0; b < fb.size(); ++b) fb[b] = {bands.data()[2 * b], bands.data()[2 * b + 1]};
        const features::SpectralConfig config = Spectral(sample_rate_hz, nfft, taper);
        const std::size_t nb = fb.size();
        std::vector<double> out(w.count * nb);
        std::vector<features::Complex<double>> scratch(ScratchFor(config, w.length));
        {
          py::gil_scoped_release release;
          for (std::size_t k = 0; k < w.count; ++k) {
            const auto r =
                features::BandEnergies<double>(w[k], config, fb, std::span<double>(out.data() + k * nb, nb), scratch);
            if (!r) Fail(w, "x", k, r.error());
          }
        }
        return PerWindowRows(w, std::move(out), nb);
      },
      py::arg("x"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(), py::kw_only(),
      py::arg("sample_rate_hz"), py::arg("bands"), py::arg("nfft") = 0, py::arg("taper") = "rectangular",
      "Energy of each frequency band: the sum of the power_spectrum bins k with lo_hz <= f_k < hi_hz (a band whose "
      "hi_hz is sample_rate_hz / 2 also takes the Nyquist bin), in (signal unit)^2. bands: (B, 2) pairs (lo_hz, "
      "hi_hz) with 0 <= lo_hz < hi_hz <= sample_rate_hz / 2; nfft and taper as in power_spectrum.\n\nx: a 1-D signal "
      "cut by window_length and hop (samples, hop defaults to window_length) -> (windows, B); a 1-D x without "
      "window_length -> (B,); a 2-D x (windows x samples) -> one row per row.");

  d.def(
      "pearson_correlation",
      [](const DoubleArray& x, const DoubleArray& y, OptionalSize window_length, OptionalSize hop) {
        if (x.ndim() != y.ndim() || !std::equal(x.shape(), x.shape() + x.ndim(), y.shape())) {
          throw py::value_error(
              fmt::format("y must have the length of x: x has shape {}, y {}", ShapeText(x), ShapeText(y)));
        }
        const Windows wx = CutWindows(x, "x", window_length, hop);
        const Windows wy = CutWindows(y, "y", window_length, hop);
        std::vector<double> out(wx.count);
        {
          py::gil_scoped_release release;
          for (std::size_t k = 0; k < wx.count; ++k) {
            const auto r = features::PearsonCorrelation<double>(wx[k], wy[k]);
            if (!r) Fail(wx, std::string_view(r.error().message).starts_with("y") ? "y" : "x", k, r.error());
            out[k] = *r;
          }
        }
        return PerWindow(wx, std::move(out));
      },
      py::arg("x"), py::arg("y"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(),
      "Pearson correlation cov(x, y) / (std x std y) of each pair of windows, as np.corrcoef, clipped to [-1, 1]; 0 "
      "when either window is constant. x, y: float64 signals of one shape, windowed alike: 1-D with window_length and "
      "hop (samples, hop defaults to window_length) -> 1-D array of windows; 1-D without window_length -> float; 2-D "
      "(windows x samples) -> one value per row.");

  d.def(
      "window_stats",
      [](const DoubleArray& x, OptionalSize window_length, OptionalSize hop, const Names& stats,
         std::optional<double> sample_rate_hz, py::ssize_t nfft, const std::string& taper) {
        const Windows w = CutWindows(x, "x", window_length, hop);
        const StatsPlan plan = MakeStatsPlan(stats, sample_rate_hz, nfft, taper);
        return PerWindowRows(w, ComputeStats(w, "x", plan), plan.which.size());
      },
      py::arg("x"), py::arg("window_length") = py::none(), py::arg("hop") = py::none(), py::kw_only(),
      py::arg("stats") = py::none(), py::arg("sample_rate_hz") = py::none(), py::arg("nfft") = 0,
      py::arg("taper") = "rectangular",
      "Several window descriptors at once (one pass over each window for all of them; the hot path of the recipe "
      "pipeline). stats: names from window_stat_names (mean, std, min, max, rms, mav, wl, skewness, kurtosis, zcr, "
      "hjorth_activity, hjorth_mobility, hjorth_complexity, spectral_centroid), in the column order wanted; default: "
      "all of them, spectral_centroid only when sample_rate_hz (Hz) is given. nfft and taper apply to "
      "spectral_centroid as in power_spectrum (the recipe pipeline uses nfft 0, rectangular). Each column equals the "
      "function of the same statistic bit for bit.\n\nx: a 1-D signal cut by window_length and hop (samples, hop "
      "defaults to window_length) -> (windows, len(stats)); a 1-D x without window_length -> (len(stats),); a 2-D x "
      "(windows x samples) -> one row per row.");

  py::class_<PyWindowStatsStream>(
      d, "WindowStatsStream",
      "Window descriptors of a signal arriving sample by sample (features::WindowStream): the "
      "first window completes at sample window_length, then one every hop samples, and each "
      "holds exactly the samples window_stats would cut, so the values are equal bit for bit.")
      .def(py::init<py::ssize_t, OptionalSize, const Names&, std::optional<double>, py::ssize_t, const std::string&>(),
           py::arg("window_length"), py::arg("hop") = py::none(), py::kw_only(), py::arg("stats") = py::none(),
           py::arg("sample_rate_hz") = py::none(), py::arg("nfft") = 0, py::arg("taper") = "rectangular",
           "window_length, hop in samples (hop defaults to window_length; window_length <= 8192); stats, "
           "sample_rate_hz, nfft, taper as in window_stats.")
      .def("push", &PyWindowStatsStream::Push, py::arg("x"),
           "Appends one sample; returns the descriptors (len(stats),) when it completes a window, else None. A "
           "non-finite "
           "sample is refused (ValueError, not pushed); a window whose descriptors overflow raises ValueError naming "
           "it.")
      .def("push_many", &PyWindowStatsStream::PushMany, py::arg("x"),
           "Appends a 1-D block of samples; returns the descriptors of the windows it completes, (windows, "
           "len(stats)). A "
           "block with a non-finite sample is refused whole.")
      .def("reset", &PyWindowStatsStream::Reset,
           "Forgets every sample (the next window completes window_length samples on).")
      .def_property_readonly("window", &PyWindowStatsStream::Window,
                             "The last min(samples pushed, window_length) samples, oldest first.")
      .def_property_readonly("stats", &PyWindowStatsStream::names, "The descriptor names, in column order.")
      .def_property_readonly("window_length", [](const PyWindowStatsStream& s) { return s.stream().window_length(); })
      .def_property_readonly("hop", [](const PyWindowStatsStream& s) { return s.stream().hop(); })
      .def_property_readonly("samples_pushed", [](const PyWindowStatsStream& s) { return s.stream().samples_pushed(); })
      .def_property_readonly("windows_completed",
                             [](const PyWindowStatsStream& s) { return s.stream().windows_completed(); });
}

void RegisterFootForce(py::module_& d) {
  std::vector<std::string> all;
  for (std::size_t i = 0; i < features::kNumDescriptors; ++i) {
    all.emplace_back(features::DescriptorName(static_cast<features::Descriptor>(i)));
  }
  std::vector<std::string> published;
  for (const auto p : features::kPublishedDescriptors) published.emplace_back(features::DescriptorName(p));
  d.attr("foot_force_descriptor_names") = py::tuple(py::cast(all));
  d.attr("published_foot_force_descriptors") = py::tuple(py::cast(published));

  d.def("foot_force_descriptors", &FootForceDescriptors, py::arg("x"), py::arg("window_length"),
        py::arg("hop") = py::none(), py::kw_only(), py::arg("descriptors") = py::none(),
        py::arg("integer") = py::none(),
        "The foot-force descriptors of Table 1 of the foot-force method over an N-sample sliding window "
        "(N = window_length): rms = sqrt(1/N sum x^2), mav = 1/N sum |x|, var = 1/(N-1) sum x^2 (no mean removal, as "
        "published), wl = sum |x_{k+1} - x_k|, var_centred = 1/(N-1) sum (x - mean)^2. descriptors: names from "
        "foot_force_descriptor_names, in column order (default: the published rms, mav, var, wl).\n\nx: a 1-D signal "
        "(ADC counts or force). hop absent: the descriptor curve of the stream, one row per sample (len(x), D); row i "
        "covers samples max(0, i-N+1)..i, so the first N-1 rows are over the filling window, as the robot and "
        "FootForceStream compute them (var, var_centred are 0 below two samples). hop given: only the full windows "
        "x[k*hop : k*hop+N], ((len(x)-N)//hop + 1, D). integer: None picks the exact path for integer dtypes; True "
        "sums whole-number samples exactly in 64-bit integers (|x| < 2^31, N x^2 < 2^63), as the robot does; False "
        "uses drift-free compensated float64 sums. window_length <= 4096.");

  d.def(
      "foot_force_full_scale",
      [](const std::string& descriptor, py::ssize_t window_length, double adc_max) {
        const auto which = ParseFootForceDescriptor(descriptor, "descriptor");
        const std::size_t n = PositiveSize(window_length, "window_length");
        if (!(std::isfinite(adc_max) && adc_max > 0.0))
          throw py::value_error(fmt::format("adc_max must be finite and > 0, got {}", adc_max));
        return features::DescriptorFullScale<double>(which, n, adc_max);
      },
      py::arg("descriptor"), py::arg("window_length"), py::arg("adc_max") = 1023.0,
      "Largest value a foot-force descriptor takes for samples in [0, adc_max] and window_length N: rms, mav: adc_max; "
      "var: adc_max^2 N/(N-1); var_centred: adc_max^2 N/(4(N-1)); wl: adc_max (N-1).");

  d.def(
      "quantise_foot_force",
      [](const DoubleArray& values, const std::string& descriptor, py::ssize_t window_length, double adc_max) {
        const auto which = ParseFootForceDescriptor(descriptor, "descriptor");
        const std::size_t n = PositiveSize(window_length, "window_length");
        if (!(std::isfinite(adc_max) && adc_max > 0.0))
          throw py::value_error(fmt::format("adc_max must be finite and > 0, got {}", adc_max));
        const auto size = static_cast<std::size_t>(values.size());
        const double* v = values.data();
        std::vector<std::uint8_t> out(size);
        for (std::size_t i = 0; i < size; ++i) {
          if (!std::isfinite(v[i]))
            throw py::value_error(fmt::format("values: value {} (flat index) is not finite ({})", i, v[i]));
          out[i] = features::QuantiseDescriptor8<double>(v[i], which, n, adc_max);
        }
        std::vector<py::ssize_t> shape(values.shape(), values.shape() + values.ndim());
        return ToNumpy(std::move(out), shape);
      },
      py::arg("values"), py::arg("descriptor"), py::arg("window_length"), py::arg("adc_max") = 1023.0,
      "The 8-bit output of the microcontroller: round(255 * value / foot_force_full_scale(descriptor, window_length, "
      "adc_max)), saturated to 0..255, as uint8 of the shape of values.");

  py::class_<PyFootForceStream>(
      d, "FootForceStream",
      "The foot-force descriptors of a stream, updated in O(1) per sample "
      "(core::SlidingWindowStats, as on the robot). After each sample the values equal the row "
      "of foot_force_descriptors(x, window_length) for that sample, bit for bit.")
      .def(py::init<py::ssize_t, const Names&, bool>(), py::arg("window_length"), py::kw_only(),
           py::arg("descriptors") = py::none(), py::arg("integer") = false,
           "window_length N in samples (1..4096); descriptors as in foot_force_descriptors; integer=True: samples are "
           "whole numbers (ADC counts) summed exactly in 64-bit integers (|x| < 2^31, N x^2 < 2^63), as "
           "foot_force_descriptors does for integer arrays.")
      .def("push", &PyFootForceStream::Push, py::arg("x"),
           "Appends one sample; returns the current values (D,). A sample the path cannot take (non-finite, too large, "
           "not a whole number on the integer path) is refused with ValueError and not pushed.")
      .def("push_many", &PyFootForceStream::PushMany, py::arg("x"),
           "Appends a 1-D block of samples; returns the values after each one, (len(x), D). A block with a sample the "
           "path cannot take is refused whole.")
      .def("reset", &PyFootForceStream::Reset, "Empties the window.")
      .def_property_readonly("values", &PyFootForceStream::Values, "The descriptors of the current window (D,).")
      .def_property_readonly("window", &PyFootForceStream::WindowSamples, "The samples in the window, oldest first.")
      .def_property_readonly("count", &PyFootForceStream::Count,
                             "Samples in the window: min(samples pushed, window_length).")
      .def_property_readonly("full", [](const PyFootForceStream& s) { return s.Count() == s.WindowLength(); })
      .def_property_readonly("window_length", &PyFootForceStream::WindowLength)
      .def_property_readonly("integer", &PyFootForceStream::Integer, "True on the exact integer path.")
      .def_property_readonly("descriptors", &PyFootForceStream::Names, "The descriptor names, in column order.");
}

void RegisterSkin(py::module_& d) {
  std::vector<std::string> sets;
  for (const auto& s : features::kSkinDescriptorSets) sets.emplace_back(s.name);
  d.attr("skin_descriptor_sets") = py::tuple(py::cast(sets));

  d.def("skin_descriptors", &SkinDescriptors, py::arg("record"), py::arg("arms") = 2, py::arg("cells_per_arm") = 7,
        py::arg("window_length") = py::none(), py::arg("hop") = py::none(),
        "The skin-vibration descriptors (Kaboli 2015) of a record of arms x cells_per_arm skin cells with 3-axis "
        "accelerometers: per cell and axis the Hjorth activity var(s), mobility sqrt(var(s')/var(s)) and complexity "
        "M(s')/M(s) (population variances, s' = np.diff(s)), and per cell the Pearson correlations of the axis pairs "
        "(x,y), (x,z), (y,z); each averaged over the cells of an arm. The vector is part-major, then arm, then "
        "axis/pair: [activity arm0 x,y,z, arm1 ...][mobility ...][complexity ...][correlation arm0 xy,xz,yz ...], "
        "12 * arms values (names: skin_descriptor_names).\n\nrecord: float64 (channels x samples), channel = cell * 3 "
        "+ axis with cells numbered arm-major (cell = arm * cells_per_arm + i), or (cells x 3 x samples); at least 3 "
        "samples. Without window_length: the whole record -> (12 * arms,). With window_length and hop (samples, hop "
        "defaults to window_length): windows record[:, k*hop : k*hop+window_length] -> (windows, 12 * arms).");

  d.def("skin_descriptor_names", &SkinNames, py::arg("arms") = 2,
        "Column names of skin_descriptors for `arms` arms, e.g. 'activity.arm0.x', 'correlation.arm1.yz'.");

  d.def("select_skin_descriptors", &SelectSkin, py::arg("values"), py::arg("arms"), py::arg("descriptor_set"),
        "The columns of a descriptor set (Kaboli 2015, table I) from full skin descriptor vectors, part order kept. "
        "descriptor_set: parts joined by '+' (activity, mobility, complexity, correlation), e.g. one of "
        "skin_descriptor_sets such as 'activity+correlation'. values: (12 * arms,) or (rows, 12 * arms).");

  py::class_<PySkinDescriptorStream>(
      d, "SkinDescriptorStream",
      "Skin descriptors of frames arriving one at a time (features::SkinDescriptorStream): "
      "at each completed window the vector skin_descriptors gives for the same samples, "
      "bit for bit.")
      .def(py::init<py::ssize_t, py::ssize_t, py::ssize_t, OptionalSize>(), py::arg("arms"), py::arg("cells_per_arm"),
           py::arg("window_length"), py::arg("hop") = py::none(),
           "arms x cells_per_arm cells (at most 16); window_length (3..256 samples), hop (samples, default "
           "window_length).")
      .def("push", &PySkinDescriptorStream::Push, py::arg("frame"),
           "Appends one frame (arms * cells_per_arm * 3 values, channel = cell * 3 + axis); returns the descriptor "
           "vector "
           "(12 * arms,) when it completes a window, else None.")
      .def("push_many", &PySkinDescriptorStream::PushMany, py::arg("frames"),
           "Appends frames (samples x channels; the transpose of skin_descriptors' record); returns the vectors of the "
           "windows completed, (windows, 12 * arms).")
      .def("reset", &PySkinDescriptorStream::Remake, "Forgets every frame.")
      .def_property_readonly("windows_completed", &PySkinDescriptorStream::WindowsCompleted)
      .def_property_readonly("arms", [](const PySkinDescriptorStream& s) { return s.layout().arms; })
      .def_property_readonly("cells_per_arm", [](const PySkinDescriptorStream& s) { return s.layout().cells_per_arm; })
      .def_property_readonly("window_length", &PySkinDescriptorStream::window_length)
      .def_property_readonly("hop", &PySkinDescriptorStream::hop);
}

}  // namespace

void RegisterDescriptors(py::module_& m) {
  py::module_ d = m.def_submodule(
      "descriptors",
      "Descriptors of signal windows (docs/descriptors.md) as numpy functions: window statistics, spectra, band "
      "energies, correlation, the foot-force and skin descriptors, batch and streaming. Samples and lengths are in "
      "samples, frequencies in Hz; inputs float64 (converted if needed), outputs float64 arrays.");
  RegisterWindowDescriptors(d);
  RegisterFootForce(d);
  RegisterSkin(d);
}

}  // namespace underfoot::python
