#pragma once
/// Fixed-size dense matrices for the heap-free core (state-space models, Kalman filters): a plain
/// row-major aggregate, products, a linear solve by Gaussian elimination with partial pivoting, and
/// the matrix exponential by scaling and squaring with a diagonal Pade approximant.
///
/// MatrixExponential follows Higham 2005, "The scaling and squaring method for the matrix exponential
/// revisited", SIAM J. Matrix Anal. Appl. 26(4), Algorithm 2.3: the [m/m] Pade approximant
/// r_m(X) = q_m(X)^{-1} p_m(X), q_m(X) = p_m(-X), with the degree m in {3, 5, 7, 9, 13} picked from the
/// 1-norm against his Table 2.3 thresholds theta_m (double precision), and for ||A||_1 > theta_13
/// the scaling A / 2^s, s = ceil(log2(||A||_1 / theta_13)), followed by s squarings. This is method 3
/// ("scaling and squaring") of Moler & Van Loan 2003, "Nineteen dubious ways to compute the
/// exponential of a matrix, twenty-five years later", SIAM Review 45(1), and the algorithm behind
/// scipy.linalg.expm (whose later Al-Mohy & Higham 2009 variant differs only in choosing s, so both
/// agree to rounding on the matrices tested). The double thresholds are used for float too: they
/// bound the truncation error far below float rounding, at the cost of a few extra squarings.
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>

namespace underfoot::core {

/// Row-major R x C matrix; element (i, j) is m(i, j). An aggregate: zero-initialised by `{}`.
template <class T, std::size_t R, std::size_t C>
struct Matrix {
  std::array<T, R * C> a{};

  static constexpr std::size_t kRows = R;
  static constexpr std::size_t kCols = C;
  constexpr T& operator()(std::size_t i, std::size_t j) { return a[i * C + j]; }
  constexpr const T& operator()(std::size_t i, std::size_t j) const { return a[i * C + j]; }

  static constexpr Matrix Identity() {
    static_assert(R == C, "Identity needs a square matrix");
    Matrix m;
    for (std::size_t i = 0; i < R; ++i) m(i, i) = T{1};
    return m;
  }
  static constexpr Matrix Diagonal(const std::array<T, R>& d) {
    static_assert(R == C, "Diagonal needs a square matrix");
    Matrix m;
    for (std::size_t i = 0; i < R; ++i) m(i, i) = d[i];
    return m;
  }
};

template <class T, std::size_t N>
using Vector = Matrix<T, N, 1>;

template <class T, std::size_t R, std::size_t K, std::size_t C>
constexpr Matrix<T, R, C> operator*(const Matrix<T, R, K>& x, const Matrix<T, K, C>& y) {
  Matrix<T, R, C> out;
  for (std::size_t i = 0; i < R; ++i) {
    for (std::size_t j = 0; j < C; ++j) {
      T s{0};
      for (std::size_t k = 0; k < K; ++k) s += x(i, k) * y(k, j);
      out(i, j) = s;
    }
  }
  return out;
}

template <class T, std::size_t R, std::size_t C>
constexpr Matrix<T, R, C> operator+(Matrix<T, R, C> x, const Matrix<T, R, C>& y) {
  for (std::size_t i = 0; i < R * C; ++i) x.a[i] += y.a[i];
  return x;
}

template <class T, std::size_t R, std::size_t C>
constexpr Matrix<T, R, C> operator-(Matrix<T, R, C> x, const Matrix<T, R, C>& y) {
  for (std::size_t i = 0; i < R * C; ++i) x.a[i] -= y.a[i];
  return x;
}

template <class T, std::size_t R, std::size_t C>
constexpr Matrix<T, R, C> operator*(T s, Matrix<T, R, C> x) {
  for (auto& v : x.a) v *= s;
  return x;
}

template <class T, std::size_t R, std::size_t C>
constexpr Matrix<T, C, R> Transpose(const Matrix<T, R, C>& x) {
  Matrix<T, C, R> out;
  for (std::size_t i = 0; i < R; ++i)
    for (std::size_t j = 0; j < C; ++j) out(j, i) = x(i, j);
  return out;
}

/// Induced 1-norm: the largest absolute column sum.
template <class T, std::size_t R, std::size_t C>
T NormOne(const Matrix<T, R, C>& x) {
  T best{0};
  for (std::size_t j = 0; j < C; ++j) {
    T s{0};
    for (std::size_t i = 0; i < R; ++i) s += std::fabs(x(i, j));
    if (s > best) best = s;
  }
  return best;
}

/// Solves a x = b for x (overwriting b) by Gaussian elimination with partial pivoting. Returns false
/// when a pivot is exactly zero (a singular to working precision only by exact cancellation; callers
/// that need a rank test make it themselves).
template <class T, std::size_t N, std::size_t C>
bool Solve(Matrix<T, N, N> a, Matrix<T, N, C>& b) {
  for (std::size_t k = 0; k < N; ++k) {
    std::size_t p = k;
    for (std::size_t i = k + 1; i < N; ++i)
      if (std::fabs(a(i, k)) > std::fabs(a(p, k))) p = i;
    if (a(p, k) == T{0}) return false;
    if (p != k) {
      for (std::size_t j = 0; j < N; ++j) std::swap(a(k, j), a(p, j));
      for (std::size_t j = 0; j < C; ++j) std::swap(b(k, j), b(p, j));
    }
    for (std::size_t i = k + 1; i < N; ++i) {
      const T f = a(i, k) / a(k, k);
      if (f == T{0}) continue;
      for (std::size_t j = k; j < N; ++j) a(i, j) -= f * a(k, j);
      for (std::size_t j = 0; j < C; ++j) b(i, j) -= f * b(k, j);
    }
  }
  for (std::size_t kk = N; kk-- > 0;) {
    for (std::size_t j = 0; j < C; ++j) {
      T s = b(kk, j);
      for (std::size_t i = kk + 1; i < N; ++i) s -= a(kk, i) * b(i, j);
      b(kk, j) = s / a(kk, kk);
    }
  }
  return true;
}

namespace detail {

// Coefficients b_j of the [m/m] Pade numerator p_m(x) = sum_j b_j x^j (Higham 2005, eq. 2.11,
// scaled to integers as in his Algorithm 2.3).
inline constexpr std::array<double, 4> kPade3 = {120.0, 60.0, 12.0, 1.0};
inline constexpr std::array<double, 6> kPade5 = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
inline constexpr std::array<double, 8> kPade7 = {17297280.0, 8648640.0, 1995840.0, 277200.0,
                                                 25200.0,    1512.0,    56.0,      1.0};
inline constexpr std::array<double, 10> kPade9 = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                                                  2162160.0,     110880.0,     3960.0,       90.0,        1.0};
inline constexpr std::array<double, 14> kPade13 = {64764752532480000.0,
                                                   32382376266240000.0,
                                                   7771770303897600.0,
                                                   1187353796428800.0,
                                                   129060195264000.0,
                                                   10559470521600.0,
                                                   670442572800.0,
                                                   33522128640.0,
                                                   1323241920.0,
                                                   40840800.0,
                                                   960960.0,
                                                   16380.0,
                                                   182.0,
                                                   1.0};
// theta_m of Higham 2005, Table 2.3 (double precision): ||A||_1 <= theta_m keeps the backward error
// of r_m below the unit roundoff 2^-53.
inline constexpr double kTheta3 = 1.495585217958292e-2;
inline constexpr double kTheta5 = 2.539398330063230e-1;
inline constexpr double kTheta7 = 9.504178996162932e-1;
inline constexpr double kTheta9 = 2.097847961257068e0;
inline constexpr double kTheta13 = 5.371920351148152e0;

// r_m(a) = (V - U)^{-1} (V + U) with V the even and U the odd part of p_m(a).
template <class T, std::size_t N, std::size_t M>
Matrix<T, N, N> PadeApproximant(const Matrix<T, N, N>& a, const std::array<double, M>& b) {
  using Mat = Matrix<T, N, N>;
  const Mat a2 = a * a;
  Mat power = Mat::Identity();  // a2^k
  Mat even;                     // sum_k b_{2k} a2^k
  Mat odd;                      // sum_k b_{2k+1} a2^k; U = a * odd
  for (std::size_t k = 0; 2 * k < M; ++k) {
    if (k > 0) power = power * a2;
    even = even + static_cast<T>(b[2 * k]) * power;
    if (2 * k + 1 < M) odd = odd + static_cast<T>(b[2 * k + 1]) * power;
  }
  const Mat u = a * odd;
  Mat num = even + u;
  Solve(even - u, num);  // q_m(a) = V - U is nonsingular for ||a||_1 <= theta_m (Higham 2005, sec. 2)
  return num;
}

}  // namespace detail

/// exp(A) by scaling and squaring with a diagonal Pade approximant (Higham 2005, Algorithm 2.3;
/// see the header comment). Heap-free; O(N^3 (m/2 + s)) operations.
template <class T, std::size_t N>
Matrix<T, N, N> MatrixExponential(const Matrix<T, N, N>& a) {
  const double norm = static_cast<double>(NormOne(a));
  if (norm <= detail::kTheta3) return detail::PadeApproximant(a, detail::kPade3);
  if (norm <= detail::kTheta5) return detail::PadeApproximant(a, detail::kPade5);
  if (norm <= detail::kTheta7) return detail::PadeApproximant(a, detail::kPade7);
  if (norm <= detail::kTheta9) return detail::PadeApproximant(a, detail::kPade9);
  int s = 0;
  if (norm > detail::kTheta13) s = static_cast<int>(std::ceil(std::log2(norm / detail::kTheta13)));
  const T scale = static_cast<T>(std::ldexp(1.0, -s));
  Matrix<T, N, N> r = detail::PadeApproximant(scale * a, detail::kPade13);
  for (int i = 0; i < s; ++i) r = r * r;
  return r;
}

}  // namespace underfoot::core
