#pragma once
// The firmware images' entry points (extern "C", defined out of line and never inlined, so that
// callgrind counts the instructions of each call by name; docs/mcu.md).
#include <cstddef>
#include <cstdint>

/// Defined in model_info.cpp, a second translation unit that includes the same generated model
/// header: every image links at least two translation units that include it, so a non-inline
/// definition in a header (an ODR violation) fails the link. Prints what was loaded.
extern "C" bool underfoot_fw_check_model();

/// foot_force_main.cpp: one ADC sample of both feet (true when a steady stride ended), and the
/// recognition of that stride (the fused vote shares into proba; returns the label).
extern "C" bool underfoot_foot_force_step(std::uint16_t left, std::uint16_t right);
extern "C" std::int32_t underfoot_foot_force_recognize(float* proba);

/// impact_pad_main.cpp: the forest's vote shares (double, as the memory function takes them).
extern "C" std::int32_t underfoot_impact_pad_predict(const float* features, double* proba);

/// forest_main.cpp: a bare forest's vote shares.
extern "C" std::int32_t underfoot_forest_predict(const float* features, float* proba);

/// svm_main.cpp: the SVM's Platt probabilities.
extern "C" std::int32_t underfoot_svm_predict(const float* features, float* proba);

/// wheel_energy_main.cpp: one frame; the label of a used sample (memberships written), else -1.
extern "C" std::int32_t underfoot_wheel_energy_step(const float* frame, double* memberships);

/// recipe_main.cpp: one sample of one stream into the recipe front end, and one window's
/// classification (features -> the view's classifier -> the smoothing; returns the classifier's label).
extern "C" void underfoot_recipe_push(std::uint8_t stream, double time_s, const double* values);
extern "C" std::int32_t underfoot_recipe_classify(std::size_t view, const double* features, double* x, double* p,
                                                  double* s);
