// Bindings: underfoot.sim (docs/python.md). The four seeded simulators (sim/*.hpp), one run at a time,
// and the sessions that `underfoot simulate <setup>` writes (the same pipelines:: functions, so the
// arrays equal the CLI's file for the same seed and settings). Every function takes the simulator's
// configuration as keyword arguments named like the C++ fields, with the C++ defaults, and returns a
// dict of numpy arrays (signals as samples x channels, float64) and metadata, "config" included.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "common.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/wheel_energy_csv.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"
#include "underfoot/sim/foot_force_sim.hpp"
#include "underfoot/sim/impact_pad_sim.hpp"
#include "underfoot/sim/omni_wheel_sim.hpp"
#include "underfoot/sim/skin_slide_sim.hpp"

namespace underfoot::python {
namespace {

// ---- Keyword arguments -> configuration structs

std::string TypeName(py::handle v) { return py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>(); }

[[noreturn]] void WrongType(const std::string& fn, const std::string& name, const char* expected, py::handle v) {
  throw py::type_error(
      fmt::format("{}(): {} must be {}, got {} {}", fn, name, expected, TypeName(v), py::repr(v).cast<std::string>()));
}

template <class Int>
Int IntegerFromPython(py::handle v, const std::string& fn, const std::string& name, const char* expected) {
  if (py::isinstance<py::bool_>(v)) WrongType(fn, name, expected, v);
  try {
    return v.cast<Int>();  // refuses floats, and integers out of the type's range
  } catch (const py::cast_error&) {
    WrongType(fn, name, expected, v);
  }
}

template <class T>
inline constexpr bool kIsVector = false;
template <class T>
inline constexpr bool kIsVector<std::vector<T>> = true;

/// A keyword's value as the C++ field's type: numbers (not bools or strings) for double, integers
/// in range for integer fields, str for strings, sequences for vectors; a TypeError otherwise.
template <class T>
T FromPython(py::handle v, const std::string& fn, const std::string& name) {
  if constexpr (std::is_same_v<T, double>) {
    if (py::isinstance<py::bool_>(v) || py::isinstance<py::str>(v)) WrongType(fn, name, "a number", v);
    try {
      return v.cast<double>();
    } catch (const py::cast_error&) {
      WrongType(fn, name, "a number", v);
    }
  } else if constexpr (std::is_integral_v<T>) {
    return IntegerFromPython<T>(v, fn, name, std::is_signed_v<T> ? "an integer (32-bit)" : "a non-negative integer");
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!py::isinstance<py::str>(v)) WrongType(fn, name, "a str", v);
    return v.cast<std::string>();
  } else {
    static_assert(kIsVector<T>, "FromPython: unsupported field type");
    if (py::isinstance<py::str>(v)) WrongType(fn, name, "a sequence of numbers", v);
    T out;
    std::size_t i = 0;
    try {
      for (const auto item : v) {
        out.push_back(FromPython<typename T::value_type>(item, fn, fmt::format("{}[{}]", name, i)));
        ++i;
      }
    } catch (const py::error_already_set&) {
      WrongType(fn, name, "a sequence of numbers", v);
    }
    return out;
  }
}

/// One keyword of a configuration struct C: sets its field from a Python value, reads it back.
template <class C>
struct Field {
  std::string name;
  std::function<void(C&, py::handle, const std::string&)> set;
  std::function<py::object(const C&)> get;
};

template <class C, class T>
Field<C> Member(const char* name, T C::*member) {
  return {name, [member, name](C& c, py::handle v, const std::string& fn) { c.*member = FromPython<T>(v, fn, name); },
          [member](const C& c) { return py::cast(c.*member); }};
}

/// The keyword arguments of one call: each is looked up in the tables added, in order, and set on
/// that table's struct; an unknown keyword is a TypeError listing the known ones.
class Keywords {
 public:
  explicit Keywords(std::string fn) : fn_(std::move(fn)) {}

  template <class C>
  Keywords& Add(const std::vector<Field<C>>& fields, C& target) {
    for (const auto& f : fields) {
      entries_.push_back({f.name, [&f, &target, this](py::handle v) { f.set(target, v, fn_); },
                          [&f, &target] { return f.get(target); }});
    }
    return *this;
  }

  void Apply(const py::kwargs& kwargs) const {
    for (const auto& [key, value] : kwargs) {
      const auto name = key.cast<std::string>();
      const auto it = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.name == name; });
      if (it == entries_.end()) {
        std::string known;
        for (const auto& e : entries_) known.append(known.empty() ? "" : ", ").append(e.name);
        throw py::type_error(
            fmt::format("{}() got an unexpected keyword argument '{}' (its keywords: {})", fn_, name, known));
      }
      it->set(value);
    }
  }

  /// Every keyword with its value in effect.
  [[nodiscard]] py::dict Resolved() const {
    py::dict d;
    for (const auto& e : entries_) d[py::str(e.name)] = e.get();
    return d;
  }

 private:
  struct Entry {
    std::string name;
    std::function<void(py::handle)> set;
    std::function<py::object()> get;
  };
  std::string fn_;
  std::vector<Entry> entries_;
};

/// "name=default, ..." for a docstring, from a default-constructed struct (so it cannot drift).
template <class C>
std::string KeywordDefaults(const std::vector<Field<C>>& fields, const C& defaults) {
  std::string out, line;
  for (const auto& f : fields) {
    const std::string item = f.name + "=" + py::repr(f.get(defaults)).template cast<std::string>();
    if (!line.empty() && line.size() + item.size() + 2 > 96) {
      out += line + ",\n";
      line.clear();
    }
    line += (line.empty() ? "    " : ", ") + item;
  }
  return out + line;
}

// ---- Labels and arrays

template <std::size_t N>
py::list Names(const std::array<std::string_view, N>& names) {
  py::list l;
  for (const auto n : names) l.append(py::str(n.data(), n.size()));
  return l;
}

py::list Names(const std::vector<std::string>& names) {
  py::list l;
  for (const auto& n : names) l.append(py::str(n));
  return l;
}

/// A class given as an index (passed through; the simulator checks its range) or as one of `names`.
template <std::size_t N>
int ClassIndex(py::handle v, const std::array<std::string_view, N>& names, const std::string& fn,
               const std::string& arg) {
  if (py::isinstance<py::str>(v)) {
    const auto name = v.cast<std::string>();
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) {
      std::string known;
      for (const auto n : names) known.append(known.empty() ? "" : ", ").append(n);
      throw py::value_error(fmt::format("{}(): {}: unknown name '{}' (known: {})", fn, arg, name, known));
    }
    return static_cast<int>(it - names.begin());
  }
  return IntegerFromPython<int>(v, fn, arg, "an index or a name");
}

py::ssize_t Ssize(std::size_t n) { return static_cast<py::ssize_t>(n); }

/// A (rows x cols) float64 array from rows of `cols` values each.
py::array_t<double> MatrixOf(std::vector<double>&& values, std::size_t cols) {
  const std::size_t rows = cols == 0 ? 0 : values.size() / cols;
  return ToNumpy(std::move(values), {Ssize(rows), Ssize(cols)});
}

// ---- foot_force

using FootForceConfig = sim::FootForceSimConfig;

const std::vector<Field<FootForceConfig>>& FootForceFields() {
  using C = FootForceConfig;
  static const std::vector<Field<C>> f = {Member("seed", &C::seed),
                                          Member("sample_rate_hz", &C::sample_rate_hz),
                                          Member("motor_frames_per_stride", &C::motor_frames_per_stride),
                                          Member("frame_period_s", &C::frame_period_s),
                                          Member("stride_period_jitter", &C::stride_period_jitter),
                                          Member("warmup_strides", &C::warmup_strides),
                                          Member("sensor_noise_counts", &C::sensor_noise_counts)};
  return f;
}

const std::vector<Field<pipelines::SimulatedWalkPlan>>& FootForcePlanFields() {
  using C = pipelines::SimulatedWalkPlan;
  static const std::vector<Field<C>> f = {Member("train_strides", &C::train_strides),
                                          Member("test_strides", &C::test_strides)};
  return f;
}

py::list FootForceChannels() { return Names(std::array<std::string_view, 2>{"left", "right"}); }

py::dict FootForceWalk(const py::object& surface, int trial, int strides, const py::kwargs& kwargs) {
  const std::string fn = "foot_force_walk";
  FootForceConfig config;
  Keywords keywords(fn);
  keywords.Add(FootForceFields(), config).Apply(kwargs);
  const int s = ClassIndex(surface, sim::kFootForceSurfaces, fn, "surface");
  sim::FootForceWalk walk;
  {
    py::gil_scoped_release release;
    walk = sim::SimulateFootForceWalk(config, s, trial, strides);
  }
  std::vector<double> signals, time;
  signals.reserve(2 * walk.samples.size());
  time.reserve(walk.samples.size());
  for (const auto& x : walk.samples) {
    signals.push_back(x.left);
    signals.push_back(x.right);
    time.push_back(x.time_s);
  }
  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), 2);
  d["time_s"] = ToNumpy(std::move(time));
  d["channel_names"] = FootForceChannels();
  d["surface"] = walk.surface;
  d["trial"] = walk.trial;
  d["class_names"] = Names(sim::kFootForceSurfaces);
  d["sample_rate_hz"] = config.sample_rate_hz;
  d["config"] = keywords.Resolved();
  return d;
}

py::dict FootForceRecording(const py::kwargs& kwargs) {
  pipelines::SimulatedWalkPlan plan;
  Keywords keywords("foot_force");
  keywords.Add(FootForcePlanFields(), plan).Add(FootForceFields(), plan.sim).Apply(kwargs);
  io::FootForceRecording rec;
  std::vector<double> signals, time;
  std::vector<std::int32_t> labels, trials;
  {
    py::gil_scoped_release release;
    rec = pipelines::SimulateFootForceRecording(plan);
    for (const auto& t : rec.trials) {
      const auto label =
          static_cast<std::int32_t>(std::find(rec.classes.begin(), rec.classes.end(), t.label) - rec.classes.begin());
      for (const auto& r : t.rows) {
        signals.push_back(r.left);
        signals.push_back(r.right);
        time.push_back(r.time_s);
        labels.push_back(label);
        trials.push_back(t.trial);
      }
    }
  }
  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), 2);
  d["time_s"] = ToNumpy(std::move(time));
  d["labels"] = ToNumpy(std::move(labels));
  d["trials"] = ToNumpy(std::move(trials));
  d["channel_names"] = FootForceChannels();
  d["class_names"] = Names(rec.classes);
  d["sample_rate_hz"] = plan.sim.sample_rate_hz;
  d["config"] = keywords.Resolved();
  return d;
}

// ---- impact_pad

using ImpactPadConfig = sim::ImpactPadSimConfig;

const std::vector<Field<ImpactPadConfig>>& ImpactPadFields() {
  using C = ImpactPadConfig;
  static const std::vector<Field<C>> f = {Member("seed", &C::seed),
                                          Member("impacts_per_run", &C::impacts_per_run),
                                          Member("slow_rate_hz", &C::slow_rate_hz),
                                          Member("fast_rate_hz", &C::fast_rate_hz),
                                          Member("contact_substeps", &C::contact_substeps),
                                          Member("rig_speed_m_s", &C::rig_speed_m_s),
                                          Member("peak_force_n", &C::peak_force_n),
                                          Member("hold_s", &C::hold_s),
                                          Member("pause_s", &C::pause_s),
                                          Member("lead_in_s", &C::lead_in_s),
                                          Member("tail_s", &C::tail_s),
                                          Member("ambient_noise_scale", &C::ambient_noise_scale)};
  return f;
}

const std::vector<Field<pipelines::ImpactPadSessionPlan>>& ImpactPadPlanFields() {
  using C = pipelines::ImpactPadSessionPlan;
  static const std::vector<Field<C>> f = {Member("trial", &C::trial), Member("set", &C::set),
                                          Member("gap_s", &C::gap_s), Member("threads", &C::threads)};
  return f;
}

constexpr std::size_t kImpactPadSlowChannels = sim::kImpactPadTactileCells + 4;

py::list ImpactPadSlowChannels() {
  py::list l;
  for (std::size_t c = 0; c < sim::kImpactPadTactileCells; ++c) l.append(py::str(fmt::format("cell{}_kpa", c)));
  for (const char* n : {"ax_g", "ay_g", "az_g", "temperature_c"}) l.append(py::str(n));
  return l;
}

/// The slow and fast frames as {"signals", "time_s", "channel_names", "sample_rate_hz"} dicts.
py::dict SlowFrames(std::span<const sim::ImpactPadSlowFrame> frames, double rate_hz) {
  std::vector<double> signals, time;
  signals.reserve(frames.size() * kImpactPadSlowChannels);
  time.reserve(frames.size());
  for (const auto& f : frames) {
    for (const float v : f.tactile_kpa) signals.push_back(v);
    for (const float v : f.accel_g) signals.push_back(v);
    signals.push_back(f.temperature_c);
    time.push_back(f.time_s);
  }
  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), kImpactPadSlowChannels);
  d["time_s"] = ToNumpy(std::move(time));
  d["channel_names"] = ImpactPadSlowChannels();
  d["sample_rate_hz"] = rate_hz;
  return d;
}

py::dict FastFrames(std::span<const sim::ImpactPadFastFrame> frames, double rate_hz) {
  std::vector<double> signals, time;
  signals.reserve(frames.size() * 2);
  time.reserve(frames.size());
  for (const auto& f : frames) {
    signals.push_back(f.acoustic);
    signals.push_back(f.capacitive);
    time.push_back(f.time_s);
  }
  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), 2);
  d["time_s"] = ToNumpy(std::move(time));
  d["channel_names"] = Names(std::array<std::string_view, 2>{"acoustic", "capacitive"});
  d["sample_rate_hz"] = rate_hz;
  return d;
}

py::dict ImpactPadRun(const py::object& terrain, int trial, int set, const py::kwargs& kwargs) {
  const std::string fn = "impact_pad_run";
  ImpactPadConfig config;
  Keywords keywords(fn);
  keywords.Add(ImpactPadFields(), config).Apply(kwargs);
  const int t = ClassIndex(terrain, sim::kImpactPadTerrains, fn, "terrain");
  sim::ImpactPadRecording rec;
  {
    py::gil_scoped_release release;
    rec = sim::ImpactPadSimulator(config).Run(t, trial, set);
  }
  std::vector<double> start, end, peak_time, peak_force;
  for (const auto& c : rec.contacts) {
    start.push_back(c.start_s);
    end.push_back(c.end_s);
    peak_time.push_back(c.peak_time_s);
    peak_force.push_back(c.peak_force_n);
  }
  py::dict contacts;
  contacts["start_s"] = ToNumpy(std::move(start));
  contacts["end_s"] = ToNumpy(std::move(end));
  contacts["peak_time_s"] = ToNumpy(std::move(peak_time));
  contacts["peak_force_n"] = ToNumpy(std::move(peak_force));
  py::dict d;
  d["slow"] = SlowFrames(rec.slow, rec.slow_rate_hz);
  d["fast"] = FastFrames(rec.fast, rec.fast_rate_hz);
  d["contacts"] = contacts;
  d["terrain"] = rec.terrain;
  d["trial"] = rec.trial;
  d["set"] = rec.set;
  d["class_names"] = Names(sim::kImpactPadTerrains);
  d["config"] = keywords.Resolved();
  return d;
}

/// The run (index into `spans`) of each frame time: frames are in time order and each run's frames
/// lie within its [first, last] span, the runs one after another.
template <class Frame>
std::vector<std::int32_t> FrameLabels(const std::vector<Frame>& frames, const std::vector<std::array<double, 2>>& spans,
                                      const std::vector<int>& terrains) {
  std::vector<std::int32_t> labels(frames.size(), -1);
  std::size_t r = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    while (r + 1 < spans.size() && frames[i].time_s > spans[r][1]) ++r;
    labels[i] = terrains[r];
  }
  return labels;
}

py::dict ImpactPadSession(const py::object& terrains, const py::kwargs& kwargs) {
  const std::string fn = "impact_pad";
  pipelines::ImpactPadSessionPlan plan;
  Keywords keywords(fn);
  keywords.Add(ImpactPadPlanFields(), plan).Add(ImpactPadFields(), plan.sim).Apply(kwargs);
  if (plan.threads < 1 || plan.threads > 256)
    throw py::value_error(fmt::format("{}(): threads = {} must be in 1..256", fn, plan.threads));
  if (terrains.is_none()) {
    for (std::size_t t = 0; t < sim::kImpactPadTerrains.size(); ++t) plan.terrains.push_back(static_cast<int>(t));
  } else if (py::isinstance<py::str>(terrains)) {  // the CLI's --terrains form: a comma list of names
    const auto text = terrains.cast<std::string>();
    for (std::size_t b = 0; b <= text.size();) {
      const std::size_t e = std::min(text.find(',', b), text.size());
      plan.terrains.push_back(ClassIndex(py::str(text.substr(b, e - b)), sim::kImpactPadTerrains, fn, "terrains"));
      b = e + 1;
    }
  } else if (py::isinstance<py::int_>(terrains) || py::hasattr(terrains, "__index__")) {  // one terrain
    plan.terrains.push_back(ClassIndex(terrains, sim::kImpactPadTerrains, fn, "terrains"));
  } else {
    std::size_t i = 0;
    for (const auto item : terrains)
      plan.terrains.push_back(ClassIndex(item, sim::kImpactPadTerrains, fn, fmt::format("terrains[{}]", i++)));
  }
  pipelines::ImpactPadSession s;
  std::vector<std::int32_t> slow_labels, fast_labels;
  {
    py::gil_scoped_release release;
    s = pipelines::SimulateImpactPadSession(plan);
    slow_labels = FrameLabels(s.frames.slow, s.run_spans, plan.terrains);
    fast_labels = FrameLabels(s.frames.fast, s.run_spans, plan.terrains);
  }
  py::dict slow = SlowFrames(s.frames.slow, plan.sim.slow_rate_hz);
  slow["labels"] = ToNumpy(std::move(slow_labels));
  s.frames.slow = {};
  py::dict fast = FastFrames(s.frames.fast, plan.sim.fast_rate_hz);
  fast["labels"] = ToNumpy(std::move(fast_labels));
  s.frames.fast = {};

  std::vector<std::int32_t> run, terrain, trial, set, impact;
  std::vector<double> start, end, peak;
  for (const auto& t : s.truth) {
    run.push_back(static_cast<std::int32_t>(t.run));
    terrain.push_back(t.terrain);
    trial.push_back(t.trial);
    set.push_back(t.set);
    impact.push_back(static_cast<std::int32_t>(t.impact));
    start.push_back(t.start_s);
    end.push_back(t.end_s);
    peak.push_back(t.peak_force_n);
  }
  py::dict impacts;
  impacts["run"] = ToNumpy(std::move(run));
  impacts["terrain"] = ToNumpy(std::move(terrain));
  impacts["trial"] = ToNumpy(std::move(trial));
  impacts["set"] = ToNumpy(std::move(set));
  impacts["impact"] = ToNumpy(std::move(impact));
  impacts["start_s"] = ToNumpy(std::move(start));
  impacts["end_s"] = ToNumpy(std::move(end));
  impacts["peak_force_n"] = ToNumpy(std::move(peak));
  std::vector<double> spans;
  for (const auto& sp : s.run_spans) spans.insert(spans.end(), sp.begin(), sp.end());
  std::vector<std::int32_t> run_terrains(plan.terrains.begin(), plan.terrains.end());

  py::dict d;
  d["slow"] = slow;
  d["fast"] = fast;
  d["impacts"] = impacts;
  d["run_terrains"] = ToNumpy(std::move(run_terrains));
  d["run_spans"] = MatrixOf(std::move(spans), 2);
  d["class_names"] = Names(sim::kImpactPadTerrains);
  d["config"] = keywords.Resolved();
  return d;
}

// ---- omni_wheel / wheel_energy

using OmniWheelConfig = sim::OmniWheelSimConfig;

const std::vector<Field<OmniWheelConfig>>& OmniWheelFields() {
  using C = OmniWheelConfig;
  static const std::vector<Field<C>> f = {Member("seed", &C::seed),
                                          Member("sample_rate_hz", &C::sample_rate_hz),
                                          Member("substeps_per_sample", &C::substeps_per_sample),
                                          Member("wheel_radius_m", &C::wheel_radius_m),
                                          Member("wheel_distance_m", &C::wheel_distance_m),
                                          Member("gear_ratio", &C::gear_ratio),
                                          Member("robot_mass_kg", &C::robot_mass_kg),
                                          Member("robot_yaw_inertia_kg_m2", &C::robot_yaw_inertia_kg_m2),
                                          Member("com_offset_m", &C::com_offset_m),
                                          Member("rotor_inertia_kg_m2", &C::rotor_inertia_kg_m2),
                                          Member("viscous_friction_nm_s", &C::viscous_friction_nm_s),
                                          Member("inductance_h", &C::inductance_h),
                                          Member("resistance_ohm", &C::resistance_ohm),
                                          Member("back_emf_v_s", &C::back_emf_v_s),
                                          Member("torque_constant_nm_a", &C::torque_constant_nm_a),
                                          Member("speed_gain_v_s", &C::speed_gain_v_s),
                                          Member("battery_nominal_v", &C::battery_nominal_v),
                                          Member("coulomb_friction_nm", &C::coulomb_friction_nm),
                                          Member("current_noise_sd_a", &C::current_noise_sd_a),
                                          Member("current_resolution_a", &C::current_resolution_a),
                                          Member("encoder_counts_per_rev", &C::encoder_counts_per_rev),
                                          Member("speed_noise_sd_rad_s", &C::speed_noise_sd_rad_s)};
  return f;
}

const std::vector<Field<pipelines::WheelEnergySessionPlan>>& WheelEnergyPlanFields() {
  using C = pipelines::WheelEnergySessionPlan;
  static const std::vector<Field<C>> f = {
      Member("trial", &C::trial),
      Member("speed_m_s", &C::speed_m_s),
      Member("run_s", &C::run_s),
      Member("known_directions_deg", &C::known_directions_deg),
      Member("unknown_before_deg", &C::unknown_before_deg),
      Member("unknown_after_deg", &C::unknown_after_deg),
      Member("known_after", &C::known_after),
      {"identification_directions_deg",
       [](C& c, py::handle v, const std::string& fn) {
         c.identification.directions_deg = FromPython<std::vector<double>>(v, fn, "identification_directions_deg");
       },
       [](const C& c) { return py::cast(c.identification.directions_deg); }},
      {"seconds_per_direction",
       [](C& c, py::handle v, const std::string& fn) {
         c.identification.seconds_per_direction = FromPython<double>(v, fn, "seconds_per_direction");
       },
       [](const C& c) { return py::cast(c.identification.seconds_per_direction); }},
      Member("settle_s", &C::settle_s),
      Member("margin_s", &C::margin_s),
      Member("new_surface_name", &C::new_surface_name),
      Member("threads", &C::threads)};
  return f;
}

constexpr std::size_t kOmniWheelChannels = 3 * sim::kOmniWheels + 4;

py::list OmniWheelChannels(bool with_omega_and_direction) {
  py::list l;
  for (const char* kind : {"current", "speed", "setpoint"})
    for (std::size_t w = 0; w < sim::kOmniWheels; ++w) l.append(py::str(fmt::format("{}_{}", kind, w)));
  l.append(py::str("set_vx"));
  l.append(py::str("set_vy"));
  if (with_omega_and_direction) {
    l.append(py::str("set_omega"));
    l.append(py::str("direction_deg"));
  }
  return l;
}

const char* ExperimentName(sim::OmniWheelExperiment e) {
  switch (e) {
    case sim::OmniWheelExperiment::kLinear:
      return "linear";
    case sim::OmniWheelExperiment::kCircle:
      return "circle";
    case sim::OmniWheelExperiment::kSquare:
      return "square";
  }
  return "?";
}

py::dict OmniWheelResult(const sim::OmniWheelRun& run, const Keywords& keywords) {
  const std::size_t n = run.samples.size();
  std::vector<double> signals, time, load, true_current, x, y, heading;
  std::vector<std::int32_t> labels, wheel_surface;
  signals.reserve(n * kOmniWheelChannels);
  for (const auto& s : run.samples) {
    signals.insert(signals.end(), s.current_a.begin(), s.current_a.end());
    signals.insert(signals.end(), s.speed_rad_s.begin(), s.speed_rad_s.end());
    signals.insert(signals.end(), s.speed_setpoint_rad_s.begin(), s.speed_setpoint_rad_s.end());
    signals.insert(signals.end(), {s.set_vx_m_s, s.set_vy_m_s, s.set_omega_rad_s, s.direction_deg});
    time.push_back(s.time_s);
    labels.push_back(s.surface);
    wheel_surface.insert(wheel_surface.end(), s.wheel_surface.begin(), s.wheel_surface.end());
    load.insert(load.end(), s.load_torque_nm.begin(), s.load_torque_nm.end());
    true_current.insert(true_current.end(), s.true_current_a.begin(), s.true_current_a.end());
    x.push_back(s.x_m);
    y.push_back(s.y_m);
    heading.push_back(s.heading_rad);
  }
  py::dict truth;
  truth["wheel_surface"] = ToNumpy(std::move(wheel_surface), {Ssize(n), Ssize(sim::kOmniWheels)});
  truth["load_torque_nm"] = MatrixOf(std::move(load), sim::kOmniWheels);
  truth["true_current_a"] = MatrixOf(std::move(true_current), sim::kOmniWheels);
  truth["x_m"] = ToNumpy(std::move(x));
  truth["y_m"] = ToNumpy(std::move(y));
  truth["heading_rad"] = ToNumpy(std::move(heading));
  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), kOmniWheelChannels);
  d["time_s"] = ToNumpy(std::move(time));
  d["labels"] = ToNumpy(std::move(labels));
  d["channel_names"] = OmniWheelChannels(true);
  d["truth"] = truth;
  d["experiment"] = ExperimentName(run.experiment);
  d["surface_a"] = run.surface_a;
  d["surface_b"] = run.surface_b;
  d["trial"] = run.trial;
  d["class_names"] = Names(sim::kOmniWheelSurfaces);
  d["sample_rate_hz"] = run.sample_rate_hz;
  d["config"] = keywords.Resolved();
  return d;
}

py::dict OmniWheelLinear(const py::object& surface, double direction_deg, double speed_m_s, double duration_s,
                         int trial, const py::kwargs& kwargs) {
  const std::string fn = "omni_wheel_linear";
  OmniWheelConfig config;
  Keywords keywords(fn);
  keywords.Add(OmniWheelFields(), config).Apply(kwargs);
  const int s = ClassIndex(surface, sim::kOmniWheelSurfaces, fn, "surface");
  sim::OmniWheelRun run;
  {
    py::gil_scoped_release release;
    run = sim::OmniWheelSimulator(config).Linear(s, direction_deg, speed_m_s, duration_s, trial);
  }
  return OmniWheelResult(run, keywords);
}

/// Circle or square: two surfaces, a size (radius or side), speed, laps, trial.
template <bool kCircle>
py::dict OmniWheelPath(const py::object& surface_a, const py::object& surface_b, double size_m, double speed_m_s,
                       int laps, int trial, const py::kwargs& kwargs) {
  const std::string fn = kCircle ? "omni_wheel_circle" : "omni_wheel_square";
  OmniWheelConfig config;
  Keywords keywords(fn);
  keywords.Add(OmniWheelFields(), config).Apply(kwargs);
  const int a = ClassIndex(surface_a, sim::kOmniWheelSurfaces, fn, "surface_a");
  const int b = ClassIndex(surface_b, sim::kOmniWheelSurfaces, fn, "surface_b");
  sim::OmniWheelRun run;
  {
    py::gil_scoped_release release;
    const sim::OmniWheelSimulator simulator(config);
    run = kCircle ? simulator.Circle(a, b, size_m, speed_m_s, laps, trial)
                  : simulator.Square(a, b, size_m, speed_m_s, laps, trial);
  }
  return OmniWheelResult(run, keywords);
}

bool ValidCommandName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

py::dict WheelEnergySession(const py::kwargs& kwargs) {
  const std::string fn = "wheel_energy";
  pipelines::WheelEnergySessionPlan plan;
  Keywords keywords(fn);
  keywords.Add(WheelEnergyPlanFields(), plan).Add(OmniWheelFields(), plan.sim).Apply(kwargs);
  if (plan.threads < 1 || plan.threads > 256)
    throw py::value_error(fmt::format("{}(): threads = {} must be in 1..256", fn, plan.threads));
  if (!plan.known_after.empty() && plan.known_directions_deg.empty())
    throw py::value_error(
        fmt::format("{}(): known_after needs known_directions_deg (its runs take their directions from it)", fn));
  if (!ValidCommandName(plan.new_surface_name))
    throw py::value_error(
        fmt::format("{}(): new_surface_name '{}' must be 1..64 letters, digits, '_' or '-' (the !identify command's "
                    "name)",
                    fn, plan.new_surface_name));
  pipelines::WheelEnergySession s;
  std::vector<double> signals, time;
  std::vector<std::int32_t> labels;
  {
    py::gil_scoped_release release;
    s = pipelines::SimulateWheelEnergySession(plan);
    const auto& frames = s.recording.frames;
    signals.reserve(frames.size() * (kOmniWheelChannels - 2));
    for (const auto& f : frames) {
      signals.insert(signals.end(), f.current_a.begin(), f.current_a.end());
      signals.insert(signals.end(), f.speed_rad_s.begin(), f.speed_rad_s.end());
      signals.insert(signals.end(), f.setpoint_rad_s.begin(), f.setpoint_rad_s.end());
      signals.insert(signals.end(), {f.set_vx_m_s, f.set_vy_m_s});
      time.push_back(f.time_s);
      const auto it = std::find(sim::kOmniWheelSurfaces.begin(), sim::kOmniWheelSurfaces.end(), f.surface);
      labels.push_back(
          it == sim::kOmniWheelSurfaces.end() ? -1 : static_cast<std::int32_t>(it - sim::kOmniWheelSurfaces.begin()));
    }
  }
  py::list phase;
  std::vector<std::int32_t> surface;
  std::vector<double> direction, start, end;
  for (const auto& g : s.segments) {
    phase.append(py::str(g.phase));
    surface.push_back(g.surface);
    direction.push_back(g.direction_deg);
    start.push_back(g.start_s);
    end.push_back(g.end_s);
  }
  py::dict segments;
  segments["phase"] = phase;
  segments["surface"] = ToNumpy(std::move(surface));
  segments["direction_deg"] = ToNumpy(std::move(direction));
  segments["start_s"] = ToNumpy(std::move(start));
  segments["end_s"] = ToNumpy(std::move(end));
  py::list commands;
  for (const auto& [frame, command] : s.recording.commands)
    commands.append(py::make_tuple(frame, io::FormatWheelEnergyCommand(command)));

  py::dict d;
  d["signals"] = MatrixOf(std::move(signals), kOmniWheelChannels - 2);
  d["time_s"] = ToNumpy(std::move(time));
  d["labels"] = ToNumpy(std::move(labels));
  d["channel_names"] = OmniWheelChannels(false);
  d["segments"] = segments;
  d["commands"] = commands;
  d["unknown_start_s"] = s.unknown_start_s;
  d["identify_start_s"] = s.identify_start_s;
  d["class_names"] = Names(sim::kOmniWheelSurfaces);
  d["sample_rate_hz"] = plan.sim.sample_rate_hz;
  d["config"] = keywords.Resolved();
  return d;
}

// ---- skin_slide

using SkinConfig = sim::SkinSlideConfig;

const std::vector<Field<SkinConfig>>& SkinFields() {
  using C = SkinConfig;
  static const std::vector<Field<C>> f = {Member("seed", &C::seed),
                                          Member("rate_hz", &C::rate_hz),
                                          Member("duration_s", &C::duration_s),
                                          Member("noise_scale", &C::noise_scale),
                                          Member("internal_oversampling", &C::internal_oversampling),
                                          Member("open_speed_mm_s", &C::open_speed_mm_s),
                                          Member("close_speed_mm_s", &C::close_speed_mm_s),
                                          Member("skin_drag_n_s_m", &C::skin_drag_n_s_m),
                                          Member("accel_noise_mg", &C::accel_noise_mg),
                                          Member("force_noise_n", &C::force_noise_n)};
  return f;
}

/// Channel-major (channels x samples) values as a C-contiguous samples x channels array.
py::array_t<double> SamplesByChannels(const std::vector<double>& channel_major, std::size_t channels,
                                      std::size_t samples) {
  std::vector<double> out(channel_major.size());
  for (std::size_t c = 0; c < channels; ++c)
    for (std::size_t t = 0; t < samples; ++t) out[t * channels + c] = channel_major[c * samples + t];
  return ToNumpy(std::move(out), {Ssize(samples), Ssize(channels)});
}

py::dict SkinSlide(const py::object& texture, double weight_kg, int trial, const std::string& behaviour,
                   const py::kwargs& kwargs) {
  const std::string fn = "skin_slide";
  SkinConfig config;
  Keywords keywords(fn);
  keywords.Add(SkinFields(), config).Apply(kwargs);
  const int t = ClassIndex(texture, sim::kSkinTextures, fn, "texture");
  if (behaviour != "sliding" && behaviour != "grip")
    throw py::value_error(fmt::format("{}(): behaviour must be 'sliding' or 'grip', got '{}'", fn, behaviour));
  const auto b = behaviour == "sliding" ? sim::SkinBehaviour::kSliding : sim::SkinBehaviour::kGrip;
  sim::SkinRecording r;
  {
    py::gil_scoped_release release;
    r = sim::SkinSlideSimulator(config).Run(t, weight_kg, trial, b);
  }
  constexpr auto kAccelChannels = static_cast<std::size_t>(sim::kSkinCells * sim::kSkinAxes);
  constexpr auto kForceChannels = static_cast<std::size_t>(sim::kSkinCells * sim::kSkinForceSensorsPerCell);
  py::list accel_names, force_names;
  for (int c = 0; c < sim::kSkinCells; ++c) {
    for (const char* axis : {"x", "y", "z"}) accel_names.append(py::str(fmt::format("cell{}_{}", c, axis)));
    for (int s = 0; s < sim::kSkinForceSensorsPerCell; ++s)
      force_names.append(py::str(fmt::format("cell{}_force{}", c, s)));
  }
  std::vector<double> time(r.samples);
  for (std::size_t i = 0; i < r.samples; ++i) time[i] = static_cast<double>(i) / r.rate_hz;
  py::array_t<bool> in_contact(Ssize(r.in_contact.size()));
  for (std::size_t c = 0; c < r.in_contact.size(); ++c) in_contact.mutable_at(Ssize(c)) = r.in_contact[c];
  py::dict d;
  d["accel"] = SamplesByChannels(r.accel, kAccelChannels, r.samples);
  d["force"] = SamplesByChannels(r.force, kForceChannels, r.samples);
  d["time_s"] = ToNumpy(std::move(time));
  d["accel_channel_names"] = accel_names;
  d["force_channel_names"] = force_names;
  d["in_contact"] = in_contact;
  d["sliding_speed_m_s"] = r.sliding_speed_m_s;
  d["slip_onset_s"] = r.slip_onset_s;
  d["texture"] = r.texture;
  d["weight_kg"] = r.weight_kg;
  d["trial"] = r.trial;
  d["behaviour"] = behaviour;
  d["class_names"] = Names(sim::kSkinTextures);
  d["sample_rate_hz"] = r.rate_hz;
  d["config"] = keywords.Resolved();
  return d;
}

}  // namespace

void RegisterSimulators(py::module_& m) {
  auto s = m.def_submodule(
      "sim",
      "The seeded simulators of the four sensing setups (docs/sim_*.md), and the recordings `underfoot "
      "simulate <setup>` writes. Configuration as keyword arguments named like the C++ fields; results as "
      "dicts of numpy arrays (signals: samples x channels, float64) with 'channel_names', 'class_names', "
      "the sample rate and the 'config' in effect.");
  s.attr("foot_force_surfaces") = Names(sim::kFootForceSurfaces);
  s.attr("impact_pad_terrains") = Names(sim::kImpactPadTerrains);
  s.attr("omni_wheel_surfaces") = Names(sim::kOmniWheelSurfaces);
  s.attr("skin_textures") = Names(sim::kSkinTextures);

  const std::string foot_cfg = KeywordDefaults(FootForceFields(), FootForceConfig{});
  s.def(
      "foot_force_walk", &FootForceWalk, py::arg("surface"), py::arg("trial") = 0, py::arg("strides") = 110,
      ("One simulated walk of the foot-force humanoid (sim::SimulateFootForceWalk): `strides` steady strides after the "
       "warm-up ones on `surface` (an index or a name of foot_force_surfaces), walk id `trial`.\n"
       "Returns {'signals': samples x 2 (left, right ADC counts 0..1023), 'time_s', 'channel_names', 'surface', "
       "'trial', 'class_names', 'sample_rate_hz', 'config'}. Deterministic in (seed, surface, trial).\n"
       "Configuration keywords (sim::FootForceSimConfig):\n" +
       foot_cfg)
          .c_str());
  s.def("foot_force", &FootForceRecording,
        ("The recording of `underfoot simulate foot_force` (pipelines::SimulateFootForceRecording): per surface, a "
         "training "
         "walk (trial 0, train_strides) and a test walk (trial 1, test_strides).\n"
         "Returns {'signals': samples x 2 (left, right ADC counts), 'time_s', 'labels' (index into 'class_names'), "
         "'trials', 'channel_names', 'class_names', 'sample_rate_hz', 'config'}.\n"
         "Keywords: " +
         KeywordDefaults(FootForcePlanFields(), pipelines::SimulatedWalkPlan{}).substr(4) + ",\n" + foot_cfg)
            .c_str());

  const std::string pad_cfg = KeywordDefaults(ImpactPadFields(), ImpactPadConfig{});
  s.def("impact_pad_run", &ImpactPadRun, py::arg("terrain"), py::arg("trial") = 0, py::arg("set") = 0,
        ("One run of the impact-pad rig (sim::ImpactPadSimulator::Run): impacts_per_run impacts on `terrain` (an index "
         "or "
         "a name of impact_pad_terrains); deterministic in (config, terrain, trial, set).\n"
         "Returns {'slow': {'signals': frames x 16 (cell0_kpa..cell11_kpa, ax_g, ay_g, az_g, temperature_c), 'time_s', "
         "'channel_names', 'sample_rate_hz'}, 'fast': {the same with acoustic, capacitive}, 'contacts': {'start_s', "
         "'end_s', 'peak_time_s', 'peak_force_n'} (ground truth per impact), 'terrain', 'trial', 'set', 'class_names', "
         "'config'}.\n"
         "Configuration keywords (sim::ImpactPadSimConfig):\n" +
         pad_cfg)
            .c_str());
  const pipelines::ImpactPadSessionPlan pad_plan;
  s.def(
      "impact_pad", &ImpactPadSession, py::arg("terrains") = py::none(),
      ("The recording of `underfoot simulate impact_pad` (pipelines::SimulateImpactPadSession): one run per terrain of "
       "`terrains` (an index or a name, a sequence of them, or a comma list as the CLI's --terrains; None: all ten), "
       "concatenated with "
       "gap_s "
       "of silence between runs.\n"
       "Returns {'slow': {'signals' (frames x 16), 'time_s', 'labels' (the run's terrain), 'channel_names', "
       "'sample_rate_hz'}, 'fast': {the same, frames x 2}, 'impacts': {'run', 'terrain', 'trial', 'set', 'impact', "
       "'start_s', 'end_s', 'peak_force_n'} (the CLI's .truth.csv), 'run_terrains', 'run_spans' (runs x [first, last] "
       "frame time), 'class_names', 'config'}.\n"
       "Keywords: " +
       KeywordDefaults(ImpactPadPlanFields(), pad_plan).substr(4) +
       ",\nand sim::ImpactPadSimConfig as in training (pipelines::ImpactPadDatasetOptions):\n" +
       KeywordDefaults(ImpactPadFields(), pad_plan.sim))
          .c_str());

  const std::string omni_cfg = KeywordDefaults(OmniWheelFields(), OmniWheelConfig{});
  // A named default plan: a temporary one inside the docstring expression makes GCC 12 -O3 warn
  // (a false maybe-uninitialized about its vectors).
  const pipelines::WheelEnergySessionPlan default_wheel_plan;
  const std::string wheel_plan = KeywordDefaults(WheelEnergyPlanFields(), default_wheel_plan).substr(4);
  const std::string omni_returns =
      "Returns {'signals': samples x 13 (current_0..2 A, speed_0..2 and setpoint_0..2 rad/s, set_vx, set_vy m/s, "
      "set_omega "
      "rad/s, direction_deg), 'time_s', 'labels' (surface under all wheels, -1 while they straddle two), "
      "'channel_names', 'truth': {'wheel_surface', 'load_torque_nm', 'true_current_a' (samples x 3), 'x_m', 'y_m', "
      "'heading_rad'}, 'experiment', 'surface_a', 'surface_b', 'trial', 'class_names', 'sample_rate_hz', 'config'}.\n"
      "Configuration keywords (sim::OmniWheelSimConfig):\n";
  s.def(
      "omni_wheel_linear", &OmniWheelLinear, py::arg("surface"), py::arg("direction_deg"), py::arg("speed_m_s") = 0.2,
      py::arg("duration_s") = 3.0, py::arg("trial") = 0,
      ("A straight run of the omni-wheel robot from rest (sim::OmniWheelSimulator::Linear) on `surface` (an index or a "
       "name of omni_wheel_surfaces), direction_deg in the robot frame.\n" +
       omni_returns + omni_cfg)
          .c_str());
  s.def("omni_wheel_circle", &OmniWheelPath<true>, py::arg("surface_a"), py::arg("surface_b"),
        py::arg("radius_m") = 1.0, py::arg("speed_m_s") = 0.2, py::arg("laps") = 2, py::arg("trial") = 0,
        ("A circle centred on the boundary x = 0 between surface_a (x < 0) and surface_b "
         "(sim::OmniWheelSimulator::Circle; "
         "defaults: the wheel-energy studies' path).\n" +
         omni_returns + omni_cfg)
            .c_str());
  s.def("omni_wheel_square", &OmniWheelPath<false>, py::arg("surface_a"), py::arg("surface_b"), py::arg("side_m") = 2.0,
        py::arg("speed_m_s") = 0.2, py::arg("laps") = 2, py::arg("trial") = 0,
        ("A square centred on the boundary x = 0 between surface_a (x < 0) and surface_b "
         "(sim::OmniWheelSimulator::Square; "
         "defaults: the wheel-energy studies' path).\n" +
         omni_returns + omni_cfg)
            .c_str());
  s.def(
      "wheel_energy", &WheelEnergySession,
      ("The recording of `underfoot simulate wheel_energy` (pipelines::SimulateWheelEnergySession): runs from rest on "
       "each known surface, on the unknown one, the identification manoeuvre after an '!identify' command, and known "
       "surfaces again.\n"
       "Returns {'signals': frames x 11 (the CSV's current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy), 'time_s', "
       "'labels' (the CSV's surface column as an index, -1 undefined), 'channel_names', 'segments': {'phase', "
       "'surface', 'direction_deg', 'start_s', 'end_s'}, 'commands': [(frame index, command line)], "
       "'unknown_start_s', 'identify_start_s', 'class_names', 'sample_rate_hz', 'config'}.\n"
       "Keywords: " +
       wheel_plan + ",\n" + omni_cfg)
          .c_str());

  s.def(
      "skin_slide", &SkinSlide, py::arg("texture"), py::arg("weight_kg") = 0.5, py::arg("trial") = 0,
      py::arg("behaviour") = "sliding",
      ("One record of the skin-vibration setup (sim::SkinSlideSimulator::Run): an object of `texture` (an index or a "
       "name "
       "of skin_textures) and weight_kg held between two forearms of 7 skin cells, behaviour 'sliding' or 'grip'.\n"
       "Returns {'accel': samples x 42 (cell0_x, cell0_y, cell0_z, cell1_x, ...; m/s^2 with gravity), 'force': samples "
       "x 42 (cell0_force0..2, ...; N), 'time_s', 'accel_channel_names', 'force_channel_names', 'in_contact' (14 "
       "cells), 'sliding_speed_m_s', 'slip_onset_s', 'texture', 'weight_kg', 'trial', 'behaviour', 'class_names', "
       "'sample_rate_hz', 'config'}. Cells 0..6 are arm 0, 7..13 arm 1.\n"
       "Configuration keywords (sim::SkinSlideConfig):\n" +
       KeywordDefaults(SkinFields(), SkinConfig{}))
          .c_str());
}

}  // namespace underfoot::python
