#include "underfoot/models/train/logistic_regression_train.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "underfoot/models/train/class_map.hpp"
#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::models::train {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The softmax of a prediction as this model has always computed it: the maximum of the scores from
// -infinity, the predicted class the largest exponential (class_map.hpp, SoftmaxVariant).
constexpr SoftmaxVariant kLogisticRegressionSoftmax{SoftmaxVariant::MaxFrom::kMinusInfinity,
                                                    SoftmaxVariant::ArgmaxOf::kExponentials};

/// G(theta) and its gradient for theta = [W (K x d, row-major), b (K)] (see the header).
class Objective {
 public:
  Objective(const RowMatrix& z, const std::vector<std::int32_t>& unit, std::size_t k, double C)
      : z_(z),
        unit_(unit),
        k_(k),
        n_(static_cast<double>(z.rows())),
        inv_cn_(1.0 / (C * static_cast<double>(z.rows()))) {}

  double operator()(const Eigen::VectorXd& theta, Eigen::VectorXd& grad) const {
    const auto d = static_cast<Eigen::Index>(z_.cols());
    const auto k = static_cast<Eigen::Index>(k_);
    const Eigen::Map<const RowMatrix> w(theta.data(), k, d);
    const Eigen::Map<const Eigen::VectorXd> b(theta.data() + k * d, k);
    // Scores s = Z W^T + 1 b^T (n x K), then per row log-sum-exp, the loss and P - T in place.
    RowMatrix s = z_ * w.transpose();
    s.rowwise() += b.transpose();
    double loss = 0.0;
    for (Eigen::Index i = 0; i < s.rows(); ++i) {
      const double top = s.row(i).maxCoeff();
      const double lse = top + std::log((s.row(i).array() - top).exp().sum());
      const auto yi = static_cast<Eigen::Index>(unit_[static_cast<std::size_t>(i)]);
      loss += lse - s(i, yi);  // -log p(y_i | x_i) = log sum_k exp(s_ik) - s_iy
      s.row(i) = (s.row(i).array() - lse).exp().matrix();
      s(i, yi) -= 1.0;  // p_ic - t_ic
    }
    grad.resize(theta.size());
    Eigen::Map<RowMatrix> gw(grad.data(), k, d);
    gw.noalias() = s.transpose() * z_;
    gw /= n_;
    gw += inv_cn_ * w;
    grad.tail(k) = s.colwise().sum().transpose() / n_;
    return loss / n_ + 0.5 * inv_cn_ * w.squaredNorm();
  }

 private:
  const RowMatrix& z_;
  const std::vector<std::int32_t>& unit_;
  std::size_t k_;
  double n_;
  double inv_cn_;
};

}  // namespace

void ValidateLogisticRegressionParams(const char* where, const LogisticRegressionParams& p) {
  if (!(p.C > 0.0) || !std::isfinite(p.C))
    throw std::invalid_argument(fmt::format("{}: params.C = {} must be a finite number > 0", where, p.C));
  if (!(p.tolerance > 0.0) || !std::isfinite(p.tolerance)) {
    throw std::invalid_argument(
        fmt::format("{}: params.tolerance = {} must be a finite number > 0", where, p.tolerance));
  }
  if (p.max_iter == 0) throw std::invalid_argument(fmt::format("{}: params.max_iter = 0 must be >= 1", where));
}

LogisticRegressionModel TrainLogisticRegression(std::span<const double> X, std::size_t rows, std::size_t dim,
                                                std::span<const std::int32_t> y, std::size_t num_classes,
                                                const LogisticRegressionParams& params) {
  constexpr const char* kWhere = "TrainLogisticRegression";
  ValidateFitInput(kWhere, X, rows, dim, y, num_classes);
  ValidateLogisticRegressionParams(kWhere, params);
  LogisticRegressionModel m;
  const ClassMap map = StartTraining(m, dim, y, num_classes);
  if (params.standardize) {
    m.mean.resize(dim);
    m.scale.resize(dim);
    for (std::size_t j = 0; j < dim; ++j) ColumnStandardisation(X, rows, dim, j, m.mean[j], m.scale[j]);
  }
  if (m.classes.size() == 1) return m;  // one class: probability 1, nothing to fit
  const std::size_t k = m.classes.size();
  RowMatrix z(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(dim));
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < dim; ++j) {
      const double v = X[i * dim + j];
      z(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          params.standardize ? (v - m.mean[j]) / m.scale[j] : v;
    }
  }
  std::vector<std::int32_t> unit(rows);
  for (std::size_t i = 0; i < rows; ++i) unit[i] = map.Output(y[i]);
  const Objective f(z, unit, k, params.C);

  // L-BFGS (Nocedal & Wright, Algorithms 7.4 and 7.5) with a backtracking Armijo line search.
  constexpr std::size_t kMemory = 10;
  const auto n_par = static_cast<Eigen::Index>(k * dim + k);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(n_par), grad, next_grad;
  double value = f(theta, grad);
  std::deque<Eigen::VectorXd> s_hist, y_hist;
  std::deque<double> rho_hist;
  std::size_t iter = 0;
  while (iter < params.max_iter && grad.lpNorm<Eigen::Infinity>() > params.tolerance) {
    ++iter;
    /// Two-loop recursion (Algorithm 7.4): direction = -H_k grad, H_0 = gamma I, gamma = s^T y / y^T y.
    Eigen::VectorXd q = grad;
    std::vector<double> a(s_hist.size());
    for (std::size_t h = s_hist.size(); h-- > 0;) {
      a[h] = rho_hist[h] * s_hist[h].dot(q);
      q -= a[h] * y_hist[h];
    }
    if (!s_hist.empty()) q *= s_hist.back().dot(y_hist.back()) / y_hist.back().squaredNorm();
    for (std::size_t h = 0; h < s_hist.size(); ++h) {
      const double beta = rho_hist[h] * y_hist[h].dot(q);
      q += (a[h] - beta) * s_hist[h];
    }
    Eigen::VectorXd direction = -q;
    double slope = grad.dot(direction);
    if (!(slope < 0.0)) {  // not a descent direction (rounding): restart from steepest descent
      s_hist.clear();
      y_hist.clear();
      rho_hist.clear();
      direction = -grad;
      slope = -grad.squaredNorm();
    }
    /// Armijo (Algorithm 3.1): the first step of t where G(theta + t d) <= G(theta) + 1e-4 t grad^T d,
    /// t = 1, 1/2, 1/4, ... (the first iteration starts at 1 / max |grad|, as H_0 is unknown).
    double step = s_hist.empty() ? std::min(1.0, 1.0 / grad.lpNorm<Eigen::Infinity>()) : 1.0;
    Eigen::VectorXd trial;
    double trial_value = 0.0;
    bool accepted = false;
    for (int halvings = 0; halvings < 60; ++halvings, step *= 0.5) {
      trial = theta + step * direction;
      trial_value = f(trial, next_grad);
      if (trial_value <= value + 1e-4 * step * slope) {
        accepted = true;
        break;
      }
      // Near the minimum G no longer resolves the decrease (|dG| ~ 1e-8 moves G by ~1e-17): a step
      // that keeps G within rounding of its value and shrinks the gradient is taken too.
      if (trial_value <= value + 1e-15 * std::abs(value) &&
          next_grad.lpNorm<Eigen::Infinity>() < grad.lpNorm<Eigen::Infinity>()) {
        accepted = true;
        break;
      }
    }
    if (!accepted) break;  // no progress left: the minimum to rounding
    Eigen::VectorXd s = trial - theta, yv = next_grad - grad;
    const double sy = s.dot(yv);
    theta = std::move(trial);
    grad = next_grad;
    value = trial_value;
    if (sy > 1e-12 * s.norm() * yv.norm()) {
      if (s_hist.size() == kMemory) {
        s_hist.pop_front();
        y_hist.pop_front();
        rho_hist.pop_front();
      }
      s_hist.push_back(std::move(s));
      y_hist.push_back(std::move(yv));
      rho_hist.push_back(1.0 / sy);
    }
  }
  m.iterations = iter;
  m.gradient_max = grad.lpNorm<Eigen::Infinity>();
  m.coef.assign(theta.data(), theta.data() + k * dim);
  m.intercept.assign(theta.data() + k * dim, theta.data() + k * dim + k);
  // The intercepts' common shift is free: centre them exactly (sum 0, as sklearn's lbfgs iterates).
  double mean_b = 0.0;
  for (const double b : m.intercept) mean_b += b;
  mean_b /= static_cast<double>(k);
  for (double& b : m.intercept) b -= mean_b;
  return m;
}

std::int32_t LogisticRegressionPredictProba(const LogisticRegressionModel& m, std::span<const double> x,
                                            std::span<double> out) {
  if (const auto only = StartPrediction(m.classes, m.num_classes, out)) return *only;
  const std::size_t k = m.classes.size();
  std::array<double, 256> small{};
  std::vector<double> large;
  double* s = small.data();
  if (k > small.size()) {
    large.resize(k);
    s = large.data();
  }
  for (std::size_t u = 0; u < k; ++u) {
    double v = m.intercept[u];
    const double* w = m.coef.data() + u * m.dim;
    for (std::size_t j = 0; j < m.dim; ++j) v += w[j] * (m.mean.empty() ? x[j] : (x[j] - m.mean[j]) / m.scale[j]);
    s[u] = v;
  }
  return SoftmaxToClasses(m.classes, std::span<double>(s, k), kLogisticRegressionSoftmax, out);
}

}  // namespace underfoot::models::train
