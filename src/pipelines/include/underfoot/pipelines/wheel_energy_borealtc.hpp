#pragma once
/// The wheel-energy method (issue 5) on the real BorealTC recordings of a skid-steer Husky A200
/// (docs/wheel_energy_borealtc.md): per sample, the energy coefficient of the two sides
///
///   U_i = |I_i| R sign(w_i) + C_e w_i,   K_e = sum_i |U_i| |I_i| / (sum_i |U_i| * I_n)
///
/// ("wheel-energy method, K_e definition", issue 5; features/energy_coefficient.hpp), i = left and
/// right side. The data has no set-points, so the model variable is a measured speed v instead of
/// the direction of motion alpha: per terrain s a polynomial surface model f_s(v) of K_e, sigma_s
/// the residual spread averaged over speed bins (the analogue of DirectionalResidualStd), and the
/// method's classifier (models/surface_membership.hpp):
///
///   p_s = N(K_e - f_s(v); 0, sigma_s) + 1e-3, normalised;  m_t = (1 - a) m_{t-1} + a p_t, normalised;
///   label = argmax m  (a = 1: no memory; the memory restarts at every run start).
///
/// Only R / C_e matters for classification (I_n scales every K_e alike), and neither is published
/// for the Husky: the ratio rho = R / C_e (in (m/s) / A, speeds as the data gives them, m/s) is a
/// candidate list chosen by inner cross-validation on the training runs, spanning the two limits
/// where the constants cancel: rho = 0, K_e = sum |w| I / (sum |w| I_n) (back-EMF only, a
/// speed-weighted current) and rho = inf, K_e = sum I^2 / (sum I I_n) (resistance only).
///
/// Evaluation: folds grouped by run (eval::BalancedGroupFolds: every run entirely in one fold,
/// stratified by terrain, balanced by samples, seeded; the scheme of the recipe pipeline's
/// protocol (b)). Every choice (speed variable, rho, polynomial degree, memory coefficient a) is
/// made per outer fold by an inner grouped cross-validation on that fold's training runs only.
/// Also chosen there: the number N of samples K_e sums over (the method's sums run over the motors
/// and the samples; N = 1 is K_e per sample).
///
/// Standstill rule: a sample whose mean side speed (|w_L| + |w_R|) / 2 is below
/// `standstill_speed` is not classified (counted as "unclassified", reported apart and as an error
/// in the all-samples accuracy), not used for fitting, and leaves the memory untouched.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/expected.hpp"
#include "underfoot/eval/metrics.hpp"
#include "underfoot/models/wheel_surface_model.hpp"

namespace underfoot::pipelines {

/// The model variable v of the surface models f_s(v).
enum class BorealSpeedVariable {
  kMeanAbsSideSpeed,  ///< (|w_L| + |w_R|) / 2, m/s: how fast the wheels turn, turning included
  kAbsForwardSpeed,   ///< |w_L + w_R| / 2, m/s: the body's forward speed (0 when spinning in place)
};
const char* SpeedVariableName(BorealSpeedVariable v);

/// f(v) = sum_j c_j t^j with t = 2 v / range - 1 (range 1 m/s, the Husky's top speed: v in [0, 1]
/// maps to t in [-1, 1], which keeps the fit well conditioned; the fitted values equal
/// numpy.polyfit's in v, the same polynomial space). Heap-free, Evaluate as the membership classifier
/// needs it. v is first clamped to [v_low, v_high] (default: no clamp): the study sets them to the
/// range of speeds a terrain was fitted on (BorealEnergyOptions::clamp_quantile), so a cubic is
/// never extrapolated beyond its data (the model is held at its edge).
struct SpeedPolynomialModel {
  std::array<double, models::kMaxPolynomialDegree + 1> coefficients{};  ///< c_0..c_degree in t
  std::size_t degree = 0;
  double range = 1.0;
  double v_low = -std::numeric_limits<double>::infinity();
  double v_high = std::numeric_limits<double>::infinity();

  [[nodiscard]] double Scaled(double v) const { return 2.0 * v / range - 1.0; }
  [[nodiscard]] double Evaluate(double v) const {
    const double t = Scaled(v < v_low ? v_low : (v > v_high ? v_high : v));
    double s = coefficients[degree];
    for (std::size_t j = degree; j-- > 0;) s = s * t + coefficients[j];
    return s;
  }
};

/// Least-squares fit (Givens QR, core/least_squares.hpp) of degree <= kMaxPolynomialDegree; refuses
/// non-finite samples, fewer samples than degree + 1 and rank-deficient designs.
core::Expected<SpeedPolynomialModel> FitSpeedPolynomialModel(std::span<const double> v, std::span<const double> ke,
                                                             std::size_t degree, double range = 1.0);

/// The analogue of models::DirectionalResidualStd over speed: the root mean square of K_e - f(v) in
/// each speed bin [k w, (k + 1) w) holding at least `min_bin_samples` samples, averaged over those
/// bins (so slow and fast driving weigh alike whatever their share of the data); the plain RMS over
/// all samples when no bin has that many.
double SpeedBinnedResidualStd(const SpeedPolynomialModel& model, std::span<const double> v, std::span<const double> ke,
                              double bin_width, std::size_t min_bin_samples);

/// One pro_XX.csv as read (native 6.5 Hz samples, no resampling).
struct BorealRun {
  std::string name;         ///< "CLASS/XX"
  std::string folder;       ///< the class folder
  std::string id;           ///< XX
  std::int32_t label = -1;  ///< class index; -1 for the MIXED run (per-sample labels)
  std::vector<double> time, cur_l, cur_r, vel_l, vel_r;
  /// Per sample class index from a `terrain` column (-1 = empty cell or a class not modelled);
  /// empty when the file has no such column.
  std::vector<std::int32_t> sample_label;
};

/// Reads a pro_XX.csv by header name (time, curL, curR, velL, velR; optional terrain) with the
/// recipe's source block (ReadStreamTable, recipe_data.hpp: its checks and DataError messages), and
/// a terrain cell that is not one of `classes` refused naming file:line.
BorealRun ReadBorealRun(const std::filesystem::path& file, const std::vector<std::string>& classes);

/// Per sample: K_e, the model variable, and whether the robot moves (the standstill rule).
struct BorealEnergySamples {
  std::vector<double> ke, v;
  std::vector<std::uint8_t> moving;
};

/// K_e of one run with R = rho, C_e = 1 (V per m/s) and I_n = nominal_current through
/// features::EnergyCoefficientStream (2 motors, over the last `energy_window` samples, reset at
/// the run start; v is then the mean over the same samples). rho = inf is the resistive limit,
/// computed as R = 1, C_e = 1e-12.
BorealEnergySamples ComputeBorealEnergy(const BorealRun& run, BorealSpeedVariable variable, double resistance_ratio,
                                        double nominal_current, std::size_t energy_window, double standstill_speed);

struct BorealEnergyOptions {
  std::vector<std::string> classes = {"ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"};
  /// Candidates chosen by inner cross-validation on the training runs of every outer fold.
  std::vector<BorealSpeedVariable> variables = {BorealSpeedVariable::kMeanAbsSideSpeed,
                                                BorealSpeedVariable::kAbsForwardSpeed};
  std::vector<double> resistance_ratios = {0.0, 0.005, 0.015, 0.05, std::numeric_limits<double>::infinity()};
  std::vector<std::size_t> degrees = {1, 2, 3, 4};
  /// Memory coefficients a besides 1 (no memory, always evaluated).
  std::vector<double> memory_coefficients = {0.3, 0.1, 0.03, 0.01};
  double nominal_current = 10.0;  ///< I_n, A: a scale of K_e only
  /// K_e over the last N samples (1 = per sample; 7 = 1.08 s at 6.5 Hz), candidates.
  std::vector<std::size_t> energy_windows = {1, 7};
  double standstill_speed = 0.02;  ///< m/s, mean |w| of the sides (2.5 steps of the data's 1/127 m/s)
  double speed_range = 1.0;        ///< m/s, the polynomial's scaling
  /// Hold each terrain's model at the edges of the speeds it was fitted on (no extrapolation):
  /// its clamp_quantile and 1 - clamp_quantile speed quantiles (0: the minimum and maximum).
  bool clamp_to_fitted_speeds = true;
  double clamp_quantile = 0.0;
  double residual_bin_width = 0.05;           ///< m/s
  std::size_t residual_min_bin_samples = 10;  ///< bins with fewer samples do not enter sigma
  std::size_t folds = 5;
  std::size_t inner_folds = 4;
  std::uint64_t seed = 1;
  /// Also the outer-CV accuracy of every fixed configuration (a diagnostic, not a selection).
  bool full_grid = true;
  /// Classify the MIXED run (models fitted on every labelled run) when present.
  bool mixed = true;
  std::string mixed_folder = "MIXED";
  std::string mixed_run = "00";
};

struct BorealEnergyConfig {
  BorealSpeedVariable variable = BorealSpeedVariable::kMeanAbsSideSpeed;
  double resistance_ratio = 0.0;
  std::size_t energy_window = 1;
  std::size_t degree = 1;
  double memory = 1.0;  ///< a
  [[nodiscard]] nlohmann::json ToJson() const;
  [[nodiscard]] std::string Describe() const;
};

struct BorealFoldResult {
  std::vector<std::string> test_runs;
  BorealEnergyConfig plain, with_memory;  ///< chosen by the inner cross-validation
  double inner_plain_accuracy = 0.0, inner_memory_accuracy = 0.0;
  std::size_t test_samples = 0;
  double plain_accuracy = 0.0, memory_accuracy = 0.0;  ///< on the fold's classified test samples
};

struct BorealRunResult {
  std::string name;
  std::int32_t label = -1;
  std::size_t fold = 0, samples = 0, standstill = 0, correct_plain = 0, correct_memory = 0;
};

/// A terrain's final model (fitted on every labelled run with the configuration the inner CV over
/// all runs chose) and its data in speed bins, for the report.
struct BorealSurfaceCurve {
  std::string terrain;
  SpeedPolynomialModel model;
  double sigma = 0.0;
  std::size_t samples = 0;
  std::vector<double> bin_centre, bin_mean, bin_sd;
  std::vector<std::size_t> bin_count;
};

/// Outer-CV accuracy of one fixed (variable, rho, degree), per memory coefficient.
struct BorealGridRow {
  BorealEnergyConfig config;
  std::vector<double> accuracy;  ///< one per BorealEnergyResult::memory_values
};

struct BorealMixedResult {
  bool present = false;
  std::string run;
  std::size_t samples = 0, labelled = 0, standstill = 0, correct_plain = 0, correct_memory = 0;
  std::vector<double> time_s;
  std::vector<std::int32_t> truth, plain, with_memory;  ///< -1: unlabelled / unclassified
};

struct BorealEnergyResult {
  /// The recipe pipeline's figure on the same data (docs/borealtc.md: wheel only, grouped by run,
  /// random forest, window by window).
  static constexpr double kRecipeWheelOnlyGroupedAccuracy = 0.7004;

  std::vector<std::string> classes;
  BorealEnergyOptions options;
  std::size_t runs = 0, samples = 0, standstill = 0;
  std::vector<std::size_t> class_samples;    ///< classified samples per class
  eval::ConfusionMatrix plain, with_memory;  ///< classified samples, grouped by run
  double baseline_accuracy = 0.0;            ///< majority class of each fold's training samples
  double largest_class_share = 0.0;          ///< the share of the largest class (a constant guess known in hindsight)
  std::vector<double> memory_values;         ///< 1 and the candidates
  /// Outer-CV accuracy with a fixed a (the other choices still made per fold by the inner CV).
  std::vector<double> accuracy_by_memory;
  std::vector<BorealFoldResult> folds;
  std::vector<BorealRunResult> run_results;
  std::vector<BorealGridRow> grid;
  /// Chosen by the inner CV over every labelled run: the models of the curves and the MIXED run.
  BorealEnergyConfig final_plain_config, final_config;
  std::vector<BorealSurfaceCurve> curves;
  BorealMixedResult mixed;
  double seconds = 0.0;

  [[nodiscard]] std::size_t classified() const { return plain.Total(); }
  /// Correct over every sample, standstill samples counted as errors.
  [[nodiscard]] double PlainAccuracyAllSamples() const;
  [[nodiscard]] double MemoryAccuracyAllSamples() const;
  [[nodiscard]] nlohmann::json ToJson() const;
};

/// Reads every `classes` folder's pro_*.csv under data_dir (sorted by id), cross-validates as the
/// header describes, and classifies the MIXED run. Throws DataError for missing folders or bad files.
BorealEnergyResult RunBorealEnergyStudy(const std::filesystem::path& data_dir, const BorealEnergyOptions& options,
                                        const std::function<void(std::string_view)>& progress = {});

/// The same on runs already read (the tests' synthetic runs); labels index options.classes.
BorealEnergyResult RunBorealEnergyStudy(const std::vector<BorealRun>& runs, const BorealRun* mixed,
                                        const BorealEnergyOptions& options,
                                        const std::function<void(std::string_view)>& progress = {});

/// Plain-text tables: headline with baseline and the recipe's figure, per class, confusion, a table.
std::string FormatBorealEnergyTables(const BorealEnergyResult& r);

/// The report section (<section> ... </section>: K_e over speed per terrain with the fitted curves,
/// the confusion heatmaps, the tables), and a whole page around it.
std::string RenderBorealEnergySection(const BorealEnergyResult& r);
void WriteBorealEnergyHtml(const BorealEnergyResult& r, const std::filesystem::path& path);

}  // namespace underfoot::pipelines
