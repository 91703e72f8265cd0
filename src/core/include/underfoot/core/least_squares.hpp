#pragma once
/// Linear least squares min ||X beta - y||_2 accumulated row by row, heap-free: the QR factorisation
/// of X updated by Givens rotations (Golub & Van Loan 2013, "Matrix Computations", 4th ed.,
/// sec. 5.1.8 and 6.5.3, "updating the QR factorisation by adding a row"). Only the P x P triangle
/// R and Q^T y are kept, so a microcontroller can fit from a stream of any length in O(P^2) per row,
/// with the stability of QR (the normal equations would square the condition number).
///
/// Rank test: QR without pivoting gives |R_kk| = the norm of column k's part orthogonal to the
/// columns before it, so |R_kk| / ||x_k|| is the sine of the angle between column k and their span;
/// below rank_tolerance (default 1e-9) the column is taken as dependent and Solve refuses.
#include <array>
#include <cmath>
#include <cstddef>
#include <span>

#include "underfoot/core/expected.hpp"

namespace underfoot::core {

template <std::size_t kMaxParams>
class GivensLeastSquares {
 public:
  explicit GivensLeastSquares(std::size_t num_params = kMaxParams)
      : p_(num_params <= kMaxParams ? num_params : kMaxParams) {}

  [[nodiscard]] std::size_t num_params() const { return p_; }
  [[nodiscard]] std::size_t rows() const { return rows_; }
  /// Residual sum of squares of the least-squares solution over the rows added so far.
  [[nodiscard]] double ResidualSumSquares() const { return rss_; }

  void Reset() { *this = GivensLeastSquares(p_); }

  /// Adds the row x (num_params values) with target y.
  void AddRow(std::span<const double> x, double y) {
    std::array<double, kMaxParams> w{};
    for (std::size_t j = 0; j < p_; ++j) {
      w[j] = x[j];
      col_norm2_[j] += x[j] * x[j];
    }
    for (std::size_t k = 0; k < p_; ++k) {
      if (w[k] == 0.0) continue;
      double& rkk = r_[k * kMaxParams + k];
      const double rho = std::hypot(rkk, w[k]);
      const double c = rkk / rho;
      const double s = w[k] / rho;
      rkk = rho;
      for (std::size_t j = k + 1; j < p_; ++j) {
        double& rkj = r_[k * kMaxParams + j];
        const double t = rkj;
        rkj = c * t + s * w[j];
        w[j] = c * w[j] - s * t;
      }
      const double t = qty_[k];
      qty_[k] = c * t + s * y;
      y = c * y - s * t;
    }
    rss_ += y * y;
    ++rows_;
  }

  /// Writes beta (num_params values). Refuses fewer rows than parameters and dependent columns.
  Expected<bool> Solve(std::span<double> beta, double rank_tolerance = 1e-9) const {
    if (rows_ < p_) return Error{"least squares: fewer rows than parameters"};
    for (std::size_t k = 0; k < p_; ++k) {
      const double norm = std::sqrt(col_norm2_[k]);
      if (!(norm > 0.0) || !(std::fabs(r_[k * kMaxParams + k]) > rank_tolerance * norm))
        return Error{"least squares: the design matrix is rank-deficient (a column depends on the others)"};
    }
    for (std::size_t k = p_; k-- > 0;) {
      double s = qty_[k];
      for (std::size_t j = k + 1; j < p_; ++j) s -= r_[k * kMaxParams + j] * beta[j];
      beta[k] = s / r_[k * kMaxParams + k];
    }
    return true;
  }

 private:
  std::array<double, kMaxParams * kMaxParams> r_{};
  std::array<double, kMaxParams> qty_{};
  std::array<double, kMaxParams> col_norm2_{};
  double rss_ = 0.0;
  std::size_t p_;
  std::size_t rows_ = 0;
};

}  // namespace underfoot::core
