#pragma once
/// The arrays of a trained RBF SVM (svm_train.hpp's SvmModel) in the scalar type of the heap-free
/// inference (models/svm_rbf.hpp): double (libsvm's numbers bit for bit) or float (the
/// microcontroller), owned here and viewed as an SvmRbfView.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "underfoot/models/svm_rbf.hpp"
#include "underfoot/models/train/svm_train.hpp"

namespace underfoot::models::train {

template <class T>
struct BasicSvmRbfArrays {
  std::vector<T> sv, coef, rho, prob_a, prob_b, mean, scale;
  std::vector<std::int32_t> label, n_sv;
  T gamma = 0;
  std::size_t dim = 0, num_classes = 0;

  /// Valid as long as this object lives and is not modified.
  [[nodiscard]] SvmRbfView<T> View() const {
    return {sv, coef, rho, prob_a, prob_b, label, n_sv, mean, scale, gamma, dim, num_classes};
  }
};
using SvmRbfArrays = BasicSvmRbfArrays<float>;
using SvmRbfArraysF64 = BasicSvmRbfArrays<double>;

/// The model's arrays converted to T (every value rounded to the nearest T; for double an exact
/// copy), checked by ValidateSvmRbf. Throws std::invalid_argument if the model is empty (dim 0 or
/// no trained class), has more than kSvmMaxClasses trained classes, or fails the validation (its
/// message, e.g. a value that is not finite in float).
template <class T = float>
BasicSvmRbfArrays<T> BuildSvmRbfArrays(const SvmModel& model);

extern template BasicSvmRbfArrays<float> BuildSvmRbfArrays<float>(const SvmModel&);
extern template BasicSvmRbfArrays<double> BuildSvmRbfArrays<double>(const SvmModel&);

}  // namespace underfoot::models::train
