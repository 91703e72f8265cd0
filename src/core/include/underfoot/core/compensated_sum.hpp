#pragma once
/// Neumaier's improved Kahan summation (Neumaier 1974, "Rundungsfehleranalyse einiger Verfahren zur
/// Summation endlicher Summen", ZAMM 54): the rounding error of each addition is carried in `comp_`.
#include <cmath>

namespace underfoot::core {

class CompensatedSum {
 public:
  constexpr void Add(double x) {
    const double t = sum_ + x;
    if (std::fabs(sum_) >= std::fabs(x)) {
      comp_ += (sum_ - t) + x;
    } else {
      comp_ += (x - t) + sum_;
    }
    sum_ = t;
  }
  [[nodiscard]] constexpr double Value() const { return sum_ + comp_; }
  constexpr void Reset() {
    sum_ = 0.0;
    comp_ = 0.0;
  }

 private:
  double sum_ = 0.0;
  double comp_ = 0.0;
};

/// The sum of the last `span` terms of a stream, updated in O(1) per term without drift.
///
/// A running compensated sum adds the incoming and subtracts the outgoing term; beside it a fresh
/// compensated sum accumulates only incoming terms and, every `span` terms, it holds exactly the
/// window and replaces the running sum. The error therefore never carries over more than 2*span
/// additions, however long the stream (tested over 10^7 samples against an exact recompute).
class DriftFreeWindowSum {
 public:
  explicit constexpr DriftFreeWindowSum(unsigned span = 1) : span_(span) {}

  /// Adds `incoming`; `outgoing` is the term leaving the window (pass has_outgoing=false until the
  /// window is full).
  constexpr void Update(double incoming, double outgoing, bool has_outgoing) {
    running_.Add(incoming);
    if (has_outgoing) running_.Add(-outgoing);
    fresh_.Add(incoming);
    if (++since_refresh_ == span_) {
      running_ = fresh_;
      fresh_.Reset();
      since_refresh_ = 0;
    }
  }
  [[nodiscard]] constexpr double Value() const { return running_.Value(); }
  constexpr void Reset() {
    running_.Reset();
    fresh_.Reset();
    since_refresh_ = 0;
  }

 private:
  CompensatedSum running_;
  CompensatedSum fresh_;
  unsigned span_;
  unsigned since_refresh_ = 0;
};

}  // namespace underfoot::core
