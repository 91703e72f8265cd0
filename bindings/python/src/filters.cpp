// Bindings: underfoot.filters (docs/python.md). The temporal filters of models/temporal_smoothing.hpp
// (EMA, HMM forward filter, the impact pad's memory function) over class probabilities, and the
// per-motor Kalman filter of core/motor_kalman.hpp. Each Python object owns one filter and its state;
// `Make` errors of the C++ library become ValueError with the library's message.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <tuple>
#include <variant>
#include <vector>

#include "common.hpp"
#include "underfoot/core/motor_kalman.hpp"
#include "underfoot/models/temporal_smoothing.hpp"

namespace underfoot::python {
namespace {

/// Classes a filter of the bindings holds (the capacity of the recipe pipeline's smoothing).
constexpr std::size_t kMaxClasses = 64;

/// Throws ValueError with the library's message (and the capacity where the message names it).
template <class T>
T Made(core::Expected<T>&& made) {
  if (!made) {
    const std::string message = made.error().message;
    if (message.find("kMaxClasses") != std::string::npos) {
      throw py::value_error(fmt::format("{} (kMaxClasses = {} in the Python bindings)", message, kMaxClasses));
    }
    throw py::value_error(message);
  }
  return std::move(*made);
}

std::size_t ClassCount(py::ssize_t num_classes) {
  if (num_classes < 1 || static_cast<std::size_t>(num_classes) > kMaxClasses) {
    throw py::value_error(
        fmt::format("num_classes must be in 1..kMaxClasses (kMaxClasses = {} in the Python bindings), got {}",
                    kMaxClasses, num_classes));
  }
  return static_cast<std::size_t>(num_classes);
}

/// Checks one row of probabilities: `classes` finite values, in [0, 1] when `unit` is set.
void CheckRow(std::span<const double> p, std::size_t classes, bool unit, const std::string& where) {
  if (p.size() != classes)
    throw py::value_error(fmt::format("{}: expected {} class probabilities, got {}", where, classes, p.size()));
  for (std::size_t j = 0; j < classes; ++j) {
    if (!std::isfinite(p[j])) throw py::value_error(fmt::format("{}, class {}: not finite ({})", where, j, p[j]));
    if (unit && !(p[j] >= 0.0 && p[j] <= 1.0)) {
      throw py::value_error(fmt::format("{}, class {}: a probability must be in [0, 1], got {}", where, j, p[j]));
    }
  }
}

/// A temporal filter over class probabilities with its Python methods: update, update_many, reset.
template <class Filter>
class PySmoother {
 public:
  PySmoother(Filter f, std::size_t classes, bool unit) : f_(std::move(f)), classes_(classes), unit_(unit) {}

  py::array_t<double> Update(const DoubleArray& p) {
    const auto v = Vector(p, "p");
    CheckRow(v, classes_, unit_, "p");
    std::vector<double> out(classes_);
    f_.Step(v, out);
    return ToNumpy(std::move(out));
  }

  py::array_t<double> UpdateMany(const DoubleArray& P) {
    const MatrixView m = Matrix(P, "P");
    if (m.cols != classes_) {
      throw py::value_error(fmt::format("P: expected {} columns (one per class), got {}", classes_, m.cols));
    }
    for (std::size_t r = 0; r < m.rows; ++r) CheckRow(m.Row(r), classes_, unit_, fmt::format("P, row {}", r));
    std::vector<double> out(m.rows * classes_);
    {
      py::gil_scoped_release release;
      for (std::size_t r = 0; r < m.rows; ++r)
        f_.Step(m.Row(r), std::span<double>(out).subspan(r * classes_, classes_));
    }
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(m.rows), static_cast<py::ssize_t>(classes_)});
  }

  void Reset() { f_.Reset(); }
  [[nodiscard]] std::size_t classes() const { return classes_; }

 private:
  Filter f_;
  std::size_t classes_;
  bool unit_;
};

using Ema = models::EmaSmoother<kMaxClasses>;
using Hmm = models::HmmForwardFilter<kMaxClasses>;
using Memory = models::MemoryFunction<kMaxClasses>;

/// EmaSmoother with its alpha (the C++ class keeps it private).
class PyEma : public PySmoother<Ema> {
 public:
  PyEma(py::ssize_t num_classes, double alpha)
      : PySmoother(Made(Ema::Make(ClassCount(num_classes), {.alpha = alpha})), static_cast<std::size_t>(num_classes),
                   false),
        alpha_(alpha) {}
  [[nodiscard]] double alpha() const { return alpha_; }

 private:
  double alpha_;
};

class PyHmm : public PySmoother<Hmm> {
 public:
  PyHmm(const DoubleArray& priors, double switch_probability)
      : PySmoother(MakeFilter(priors, switch_probability), static_cast<std::size_t>(priors.size()), true),
        q_(switch_probability) {
    const auto v = Vector(priors, "priors");
    double sum = 0.0;
    for (const double x : v) sum += x;
    for (const double x : v) priors_.push_back(x / sum);
  }
  [[nodiscard]] double switch_probability() const { return q_; }
  [[nodiscard]] py::array_t<double> priors() const { return ToNumpy(std::vector<double>(priors_)); }

 private:
  static Hmm MakeFilter(const DoubleArray& priors, double q) {
    const auto v = Vector(priors, "priors");
    for (std::size_t j = 0; j < v.size(); ++j) {
      if (!std::isfinite(v[j])) throw py::value_error(fmt::format("priors, class {}: not finite ({})", j, v[j]));
    }
    return Made(Hmm::Make(v, {.switch_probability = q}));
  }
  double q_;
  std::vector<double> priors_;
};

class PyMemory : public PySmoother<Memory> {
 public:
  PyMemory(py::ssize_t num_classes, const models::MemoryFunctionConfig& config)
      : PySmoother(MakeFilter(num_classes, config), static_cast<std::size_t>(num_classes), true), config_(config) {}
  [[nodiscard]] const models::MemoryFunctionConfig& config() const { return config_; }

 private:
  static Memory MakeFilter(py::ssize_t num_classes, const models::MemoryFunctionConfig& config) {
    if (config.form != models::MemoryForm::kLinear && config.form != models::MemoryForm::kPolynomial &&
        config.form != models::MemoryForm::kExponential) {
      throw py::value_error("config.form is not a MemoryForm");
    }
    return Made(Memory::Make(ClassCount(num_classes), config));
  }
  models::MemoryFunctionConfig config_;
};

models::MemoryForm ParseForm(const std::variant<models::MemoryForm, std::string>& form) {
  if (const auto* f = std::get_if<models::MemoryForm>(&form)) return *f;
  const std::string& s = std::get<std::string>(form);
  if (s == "linear") return models::MemoryForm::kLinear;
  if (s == "polynomial") return models::MemoryForm::kPolynomial;
  if (s == "exponential") return models::MemoryForm::kExponential;
  throw py::value_error(fmt::format("form: expected 'linear', 'polynomial' or 'exponential', got '{}'", s));
}

// ---------------------------------------------------------------------------------------------
// Motor Kalman filter

template <std::size_t N>
std::array<double, N * N> SquareMatrix(const DoubleArray& a, const char* name) {
  if (a.ndim() != 2 || a.shape(0) != static_cast<py::ssize_t>(N) || a.shape(1) != static_cast<py::ssize_t>(N)) {
    throw py::value_error(
        fmt::format("{}: expected a {}x{} matrix, got a {}-D array of {} values", name, N, N, a.ndim(), a.size()));
  }
  std::array<double, N * N> out{};
  std::copy(a.data(), a.data() + N * N, out.begin());
  return out;
}

template <class M>
py::array_t<double> MatrixToNumpy(const M& m, py::ssize_t rows, py::ssize_t cols) {
  return ToNumpy(std::vector<double>(m.a.begin(), m.a.end()), {rows, cols});
}

void CheckFiniteValue(double v, const char* name) {
  if (!std::isfinite(v)) throw py::value_error(fmt::format("{} must be finite, got {}", name, v));
}

class PyMotorKalman {
  using Filter = core::MotorKalmanFilter<double>;

 public:
  explicit PyMotorKalman(const core::MotorKalmanConfig& config) : config_(config), f_(Made(Filter::Make(config))) {}

  std::tuple<double, double, double> Step(double current, double speed, double setpoint) {
    CheckFiniteValue(current, "current");
    CheckFiniteValue(speed, "speed");
    CheckFiniteValue(setpoint, "setpoint");
    const auto e = f_.Step(s_, current, speed, setpoint);
    return {e.current, e.speed, e.load_torque};
  }

  py::array_t<double> StepMany(const DoubleArray& current, const DoubleArray& speed, const DoubleArray& setpoint) {
    const auto i = Vector(current, "current");
    const auto w = Vector(speed, "speed");
    const auto u = Vector(setpoint, "setpoint");
    if (w.size() != i.size())
      throw py::value_error(fmt::format("speed has {} samples, current has {}", w.size(), i.size()));
    if (u.size() != i.size())
      throw py::value_error(fmt::format("setpoint has {} samples, current has {}", u.size(), i.size()));
    const auto check = [](std::span<const double> v, const char* name) {
      for (std::size_t k = 0; k < v.size(); ++k) {
        if (!std::isfinite(v[k])) throw py::value_error(fmt::format("{}, sample {}: not finite ({})", name, k, v[k]));
      }
    };
    check(i, "current");
    check(w, "speed");
    check(u, "setpoint");
    std::vector<double> out(3 * i.size());
    {
      py::gil_scoped_release release;
      for (std::size_t k = 0; k < i.size(); ++k) {
        const auto e = f_.Step(s_, i[k], w[k], u[k]);
        out[3 * k] = e.current;
        out[3 * k + 1] = e.speed;
        out[3 * k + 2] = e.load_torque;
      }
    }
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(i.size()), 3});
  }

  void Reset() { f_.Reset(s_); }
  [[nodiscard]] const Filter& filter() const { return f_; }
  [[nodiscard]] const core::MotorKalmanState<double>& state() const { return s_; }
  [[nodiscard]] const core::MotorKalmanConfig& config() const { return config_; }

 private:
  core::MotorKalmanConfig config_;
  Filter f_;
  core::MotorKalmanState<double> s_{};
};

PyMotorKalman MakeMotorKalman(double sample_period, double inertia, double viscous_friction, double inductance,
                              double resistance, double back_emf_constant, std::optional<double> torque_constant,
                              double controller_gain, const std::optional<DoubleArray>& process_noise,
                              const std::optional<DoubleArray>& measurement_noise,
                              const std::optional<DoubleArray>& initial_covariance, double setpoint_change_threshold) {
  core::MotorKalmanConfig c;
  c.sample_period = sample_period;
  c.motor.inertia = inertia;
  c.motor.viscous_friction = viscous_friction;
  c.motor.inductance = inductance;
  c.motor.resistance = resistance;
  c.motor.back_emf_constant = back_emf_constant;
  c.motor.torque_constant = torque_constant;
  c.motor.controller_gain = controller_gain;
  if (process_noise) c.process_noise = SquareMatrix<3>(*process_noise, "process_noise");
  if (measurement_noise) c.measurement_noise = SquareMatrix<2>(*measurement_noise, "measurement_noise");
  if (initial_covariance) c.initial_covariance = SquareMatrix<3>(*initial_covariance, "initial_covariance");
  c.setpoint_change_threshold = setpoint_change_threshold;
  return PyMotorKalman(c);
}

// ---------------------------------------------------------------------------------------------
// Registration

template <class Class>
void SmootherMethods(Class& cls, const char* update_doc) {
  using T = typename Class::type;
  cls.def("update", &T::Update, py::arg("p"), update_doc)
      .def("update_many", &T::UpdateMany, py::arg("P"),
           "update() over each row of P (rows x num_classes, one row per window, in time order); returns the smoothed "
           "rows, (rows, num_classes).")
      .def("reset", &T::Reset, "Forgets the past: the next update starts afresh.")
      .def_property_readonly("num_classes", &T::classes);
}

void RegisterSmoothers(py::module_& f) {
  py::class_<PyEma> ema(f, "EmaSmoother",
                        "Exponential moving average of class probabilities (models::EmaSmoother): s_t = (1 - alpha) "
                        "s_{t-1} + alpha p_t, s_0 = p_0.");
  ema.def(py::init<py::ssize_t, double>(), py::arg("num_classes"), py::arg("alpha"),
          "num_classes in 1..64; alpha in (0, 1], the weight of the newest window.")
      .def_property_readonly("alpha", &PyEma::alpha);
  SmootherMethods(ema,
                  "Feeds the probabilities of the next window, p (num_classes finite values), and returns the smoothed "
                  "ones, (num_classes,).");

  py::class_<PyHmm> hmm(f, "HmmForwardFilter",
                        "Forward algorithm of a hidden Markov chain over the classes (models::HmmForwardFilter): the "
                        "class stays with probability 1 - q and moves to each other class with q / (C - 1); "
                        "predicted_j = (1 - q) b_{t-1}(j) + q / (C - 1) (1 - b_{t-1}(j)), b_t(j) proportional to "
                        "predicted_j (p_t(j) + 1e-3), b_{-1} = the priors (normalised).");
  hmm.def(py::init<const DoubleArray&, double>(), py::arg("priors"), py::arg("switch_probability"),
          "priors: the class shares of the training set (2..64 values, each > 0; normalised to sum 1); "
          "switch_probability q in [0, 1).")
      .def_property_readonly("switch_probability", &PyHmm::switch_probability)
      .def_property_readonly("priors", &PyHmm::priors, "The priors normalised to sum 1.")
      .def_property_readonly_static(
          "emission_floor", [](const py::object&) { return Hmm::kEmissionFloor; },
          "eps added to each probability before it weighs the prediction (1e-3).");
  SmootherMethods(hmm,
                  "Feeds the classifier's probabilities of the next window, p (num_classes values in [0, 1]), and "
                  "returns the filtered posterior b_t, (num_classes,), summing to 1.");

  py::enum_<models::MemoryForm>(f, "MemoryForm", "The forms of the memory function's f1 and f2.")
      .value("linear", models::MemoryForm::kLinear, "f1(s) = a s, f2(p) = b p")
      .value("polynomial", models::MemoryForm::kPolynomial, "f1(s) = s^a, f2(p) = p^b")
      .value("exponential", models::MemoryForm::kExponential, "f1(s) = e^(a s), f2(p) = e^(b p)");

  const models::MemoryFunctionConfig defaults{};
  py::class_<models::MemoryFunctionConfig>(f, "MemoryFunctionConfig",
                                           "The memory function's form and constants (models::MemoryFunctionConfig).")
      .def(py::init([](const std::variant<models::MemoryForm, std::string>& form, double a, double b) {
             return models::MemoryFunctionConfig{.form = ParseForm(form), .a = a, .b = b};
           }),
           py::arg("form") = defaults.form, py::arg("a") = defaults.a, py::arg("b") = defaults.b,
           "form: a MemoryForm or its name ('linear', 'polynomial', 'exponential'); a: f1's constant, b: f2's "
           "constant, both in (0, 50) (checked when a MemoryFunction is made). Defaults: the published exponential, "
           "a = 3, b = 8.")
      .def_readwrite("form", &models::MemoryFunctionConfig::form)
      .def_readwrite("a", &models::MemoryFunctionConfig::a)
      .def_readwrite("b", &models::MemoryFunctionConfig::b)
      .def("__repr__", [](const models::MemoryFunctionConfig& c) {
        return fmt::format("MemoryFunctionConfig(form='{}', a={}, b={})", models::MemoryFormName(c.form), c.a, c.b);
      });

  py::class_<PyMemory> memory(f, "MemoryFunction",
                              "The impact pad's memory function over consecutive steps (models::MemoryFunction): "
                              "s_{k+1,i} = f1(s_{k,i}) + f2(p_{k+1,i}), then normalised to sum 1, with s_0 = p_0 "
                              "(normalised); f1, f2 from MemoryFunctionConfig.");
  memory
      .def(py::init<py::ssize_t, const models::MemoryFunctionConfig&>(), py::arg("num_classes"),
           py::arg("config") = models::MemoryFunctionConfig{}, "num_classes in 1..64; config: a MemoryFunctionConfig.")
      .def_property_readonly("config", &PyMemory::config);
  SmootherMethods(memory,
                  "Feeds the probabilities of the next step, p (num_classes values in [0, 1]), and returns the memory "
                  "s, (num_classes,), summing to 1.");
}

void RegisterKalman(py::module_& f) {
  const core::MotorKalmanConfig d{};
  py::class_<PyMotorKalman>(
      f, "MotorKalmanFilter",
      "Discrete Kalman filter of one DC motor under a proportional speed controller (core::MotorKalmanFilter, the "
      "wheel-energy method): state [current I (A), speed w (rad/s), load torque (N m)], input the speed set-point "
      "(rad/s), measured [I, w]; zero-order-hold discretisation (scipy.signal.cont2discrete 'zoh'), Joseph-form "
      "update. Reset rule: a fresh filter, or a set-point that moves by more than setpoint_change_threshold, starts "
      "from that sample's measurement, [I, w, k_t I - b w], with the initial covariance.")
      .def(py::init(&MakeMotorKalman), py::kw_only(), py::arg("sample_period") = d.sample_period,
           py::arg("inertia") = d.motor.inertia, py::arg("viscous_friction") = d.motor.viscous_friction,
           py::arg("inductance") = d.motor.inductance, py::arg("resistance") = d.motor.resistance,
           py::arg("back_emf_constant") = d.motor.back_emf_constant, py::arg("torque_constant") = py::none(),
           py::arg("controller_gain") = d.motor.controller_gain, py::arg("process_noise") = py::none(),
           py::arg("measurement_noise") = py::none(), py::arg("initial_covariance") = py::none(),
           py::arg("setpoint_change_threshold") = d.setpoint_change_threshold,
           "SI units: sample_period T (s), inertia J (kg m^2), viscous_friction b (N m s/rad), inductance L (H), "
           "resistance R (Ohm), back_emf_constant C_e (V s/rad), torque_constant k_t (N m/A; None: k_t = C_e), "
           "controller_gain k_p (V s/rad); process_noise Q (3x3, symmetric PSD; default diag(1e-5, 1e-2, 1e-8)), "
           "measurement_noise R (2x2, symmetric PD; default diag(1e-4, 0.25)), initial_covariance P0 (3x3; None: G R "
           "G^T + Q), setpoint_change_threshold (rad/s, 0: any change resets). Defaults: the published robot's "
           "motors at 30 Hz.")
      .def("step", &PyMotorKalman::Step, py::arg("current"), py::arg("speed"), py::arg("setpoint"),
           "One sample: measured current (A) and speed (rad/s), and the set-point (rad/s) in force over the period "
           "ending with it. Returns the estimate (current, speed, load_torque).")
      .def("step_many", &PyMotorKalman::StepMany, py::arg("current"), py::arg("speed"), py::arg("setpoint"),
           "step() over 1-D arrays of equal length, in order; returns (n, 3): current, speed, load_torque.")
      .def("reset", &PyMotorKalman::Reset, "Makes the filter fresh: the next sample initialises it.")
      .def_property_readonly(
          "state", [](const PyMotorKalman& k) { return MatrixToNumpy(k.state().x, 3, 1).attr("reshape")(3); },
          "The state estimate [I, w, load torque] (3,) (zeros before the first sample).")
      .def_property_readonly(
          "covariance", [](const PyMotorKalman& k) { return MatrixToNumpy(k.state().p, 3, 3); },
          "The state covariance P (3x3).")
      .def_property_readonly("started", [](const PyMotorKalman& k) { return k.state().started; })
      .def_property_readonly(
          "ad", [](const PyMotorKalman& k) { return MatrixToNumpy(k.filter().Ad(), 3, 3); },
          "The discrete state matrix Ad (3x3).")
      .def_property_readonly(
          "bd", [](const PyMotorKalman& k) { return MatrixToNumpy(k.filter().Bd(), 3, 1).attr("reshape")(3); },
          "The discrete input matrix Bd as (3,).")
      .def_property_readonly(
          "initial_covariance",
          [](const PyMotorKalman& k) { return MatrixToNumpy(k.filter().InitialCovariance(), 3, 3); },
          "P0 (3x3) as the filter uses it.")
      .def_property_readonly(
          "torque_constant", [](const PyMotorKalman& k) { return k.config().motor.TorqueConstant(); },
          "k_t (N m/A) in use.");
}

}  // namespace

void RegisterFilters(py::module_& m) {
  py::module_ f = m.def_submodule(
      "filters",
      "Temporal filters (docs/python.md): smoothing of class probabilities over consecutive windows (EmaSmoother, "
      "HmmForwardFilter, MemoryFunction) and the per-motor Kalman filter (MotorKalmanFilter).");
  RegisterSmoothers(f);
  RegisterKalman(f);
}

}  // namespace underfoot::python
