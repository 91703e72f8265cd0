#include "underfoot/pipelines/wheel_energy_core.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "underfoot/io/model_file.hpp"
#include "underfoot/pipelines/model_names.hpp"

namespace underfoot::pipelines {

using nlohmann::json;

WheelEnergyFrontEndConfig OmniWheelFrontEndConfig() {
  WheelEnergyFrontEndConfig c;
  c.kalman.motor.controller_gain = 20.0;
  c.kalman.sample_period = 1.0 / 30.0;
  c.energy.num_motors = kWheelEnergyMotors;
  c.compensate_viscous_friction = true;
  return c;
}

json ToJson(const WheelEnergyFrontEndConfig& c) {
  const auto& m = c.kalman.motor;
  json motor = {{"inertia", m.inertia},
                {"viscous_friction", m.viscous_friction},
                {"inductance", m.inductance},
                {"resistance", m.resistance},
                {"back_emf_constant", m.back_emf_constant},
                {"torque_constant", m.TorqueConstant()},
                {"controller_gain", m.controller_gain}};
  json kalman = {{"motor", motor},
                 {"sample_period", c.kalman.sample_period},
                 {"process_noise", c.kalman.process_noise},
                 {"measurement_noise", c.kalman.measurement_noise},
                 {"setpoint_change_threshold", c.kalman.setpoint_change_threshold}};
  kalman["initial_covariance"] = c.kalman.initial_covariance ? json(*c.kalman.initial_covariance) : json(nullptr);
  return json{{"kalman", kalman},
              {"energy",
               {{"resistance", c.energy.resistance},
                {"back_emf_constant", c.energy.back_emf_constant},
                {"nominal_current", c.energy.nominal_current}}},
              {"use_filter", c.use_filter},
              {"compensate_viscous_friction", c.compensate_viscous_friction}};
}

namespace {

const json& Field(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw std::invalid_argument(fmt::format("field '{}{}' is missing", where, key));
  return j.at(key);
}

double Number(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw std::invalid_argument(fmt::format("field '{}{}' must be a finite number", where, key));
  return v.get<double>();
}

template <std::size_t N>
std::array<double, N> Numbers(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_array() || v.size() != N)
    throw std::invalid_argument(fmt::format("field '{}{}' must be an array of {} numbers", where, key, N));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
      throw std::invalid_argument(fmt::format("field '{}{}[{}]' must be a finite number", where, key, i));
    out[i] = v[i].get<double>();
  }
  return out;
}

}  // namespace

WheelEnergyFrontEndConfig FrontEndConfigFromJson(const json& j) {
  WheelEnergyFrontEndConfig c;
  const json& k = Field(j, "kalman", "");
  const json& m = Field(k, "motor", "kalman.");
  auto& p = c.kalman.motor;
  p.inertia = Number(m, "inertia", "kalman.motor.");
  p.viscous_friction = Number(m, "viscous_friction", "kalman.motor.");
  p.inductance = Number(m, "inductance", "kalman.motor.");
  p.resistance = Number(m, "resistance", "kalman.motor.");
  p.back_emf_constant = Number(m, "back_emf_constant", "kalman.motor.");
  p.torque_constant = Number(m, "torque_constant", "kalman.motor.");
  p.controller_gain = Number(m, "controller_gain", "kalman.motor.");
  c.kalman.sample_period = Number(k, "sample_period", "kalman.");
  c.kalman.process_noise = Numbers<9>(k, "process_noise", "kalman.");
  c.kalman.measurement_noise = Numbers<4>(k, "measurement_noise", "kalman.");
  c.kalman.setpoint_change_threshold = Number(k, "setpoint_change_threshold", "kalman.");
  if (const json& ic = Field(k, "initial_covariance", "kalman."); !ic.is_null())
    c.kalman.initial_covariance = Numbers<9>(k, "initial_covariance", "kalman.");
  const json& e = Field(j, "energy", "");
  c.energy.resistance = Number(e, "resistance", "energy.");
  c.energy.back_emf_constant = Number(e, "back_emf_constant", "energy.");
  c.energy.nominal_current = Number(e, "nominal_current", "energy.");
  c.energy.num_motors = kWheelEnergyMotors;
  const json& f = Field(j, "use_filter", "");
  if (!f.is_boolean()) throw std::invalid_argument("field 'use_filter' must be true or false");
  c.use_filter = f.get<bool>();
  const json& v = Field(j, "compensate_viscous_friction", "");
  if (!v.is_boolean()) throw std::invalid_argument("field 'compensate_viscous_friction' must be true or false");
  c.compensate_viscous_friction = v.get<bool>();
  // The same checks as the front end's constructor, so a bad file is refused at load.
  if (auto ok = core::MotorKalmanFilter<double>::Make(c.kalman); !ok) throw std::invalid_argument(ok.error().message);
  if (auto ok = features::detail::ValidateEnergyConfig(c.energy); !ok) throw std::invalid_argument(ok.error().message);
  return c;
}

namespace {
features::WheelEnergyFrontEndCore<double> MakeCore(const WheelEnergyFrontEndConfig& c) {
  auto f = features::WheelEnergyFrontEndCore<double>::Make(c);
  if (!f) throw std::invalid_argument(f.error().message);
  return *f;
}
}  // namespace

WheelEnergyFrontEnd::WheelEnergyFrontEnd(const WheelEnergyFrontEndConfig& config)
    : config_(config), core_(MakeCore(config)) {}

void CheckWheelEnergyFrame(const WheelEnergyFrame& f) {
  for (std::size_t i = 0; i < kWheelEnergyMotors; ++i)
    if (!std::isfinite(f.current_a[i]) || !std::isfinite(f.speed_rad_s[i]) || !std::isfinite(f.setpoint_rad_s[i]))
      throw std::invalid_argument(
          fmt::format("wheel-energy frame: motor {} has a non-finite current, speed or set-point", i));
  if (!std::isfinite(f.set_vx_m_s) || !std::isfinite(f.set_vy_m_s))
    throw std::invalid_argument("wheel-energy frame: the set velocity is not finite");
}

EnergySample WheelEnergyFrontEnd::Step(const WheelEnergyFrame& f) {
  CheckWheelEnergyFrame(f);
  return core_.Step(f);
}

SurfaceEntry FitSurfaceEntry(const std::string& name, std::span<const double> alpha, std::span<const double> ke,
                             const models::HarmonicBasis& basis, const std::string& source) {
  auto m = models::FitHarmonicSurfaceModel(alpha, ke, basis);
  if (!m) throw std::invalid_argument(fmt::format("surface '{}': {}", name, m.error().message));
  auto sd = models::DirectionalResidualStd(*m, alpha, ke);
  if (!sd) throw std::invalid_argument(fmt::format("surface '{}': {}", name, sd.error().message));
  if (!(*sd > 0.0))
    throw std::invalid_argument(
        fmt::format("surface '{}': the residual spread is 0 (too few samples per direction)", name));
  SurfaceEntry e;
  e.name = name;
  e.model = *m;
  e.sigma = *sd;
  e.source = source;
  e.samples = alpha.size();
  std::array<bool, models::kDirectionBins> seen{};
  for (const double a : alpha) seen[models::DirectionBin(a)] = true;
  if (source != "measured")
    for (std::size_t b = 0; b < models::kDirectionBins; ++b)
      if (seen[b]) e.directions_deg.push_back(static_cast<double>(b) * models::kDirectionBinWidthDegrees);
  return e;
}

void ApplySpreadPrior(SurfaceEntry& e, const SurfaceDatabase& db) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto& s : db.surfaces)
    if (s.source == "measured" && std::fabs(s.model.amplitude[0]) > 0.0) {
      sum += s.sigma / std::fabs(s.model.amplitude[0]);
      ++n;
    }
  if (n > 0) e.sigma = std::max(e.sigma, sum / static_cast<double>(n) * std::fabs(e.model.amplitude[0]));
}

std::vector<std::string> SurfaceDatabase::Names() const {
  std::vector<std::string> n;
  for (const auto& s : surfaces) n.push_back(s.name);
  return n;
}

int SurfaceDatabase::Find(const std::string& name) const {
  for (std::size_t i = 0; i < surfaces.size(); ++i)
    if (surfaces[i].name == name) return static_cast<int>(i);
  return -1;
}

void SurfaceDatabase::Upsert(const SurfaceEntry& entry) {
  const int i = Find(entry.name);
  if (i >= 0)
    surfaces[static_cast<std::size_t>(i)] = entry;
  else
    surfaces.push_back(entry);
}

json ToJson(const SurfaceDatabase& db) {
  json list = json::array();
  for (const auto& s : db.surfaces) {
    const auto& b = s.model.basis;
    list.push_back(json{{"name", s.name},
                        {"amplitude", s.model.amplitude},
                        {"basis", {b.order1, b.phase1_degrees, b.order2, b.phase2_degrees}},
                        {"sigma", s.sigma},
                        {"source", s.source},
                        {"samples", s.samples},
                        {"directions_deg", s.directions_deg}});
  }
  return json{{"surfaces", list}};
}

SurfaceDatabase SurfaceDatabaseFromJson(const json& j, const std::string& name) {
  const auto fail = [&](const std::string& field, const std::string& problem) {
    return io::ModelFileError(fmt::format("{}: field '{}': {}", name, field, problem));
  };
  if (!j.is_object() || !j.contains("surfaces") || !j["surfaces"].is_array())
    throw fail("surfaces", "missing or not an array");
  if (j["surfaces"].size() > kMaxSurfaceDatabaseSurfaces)
    throw fail("surfaces",
               fmt::format("has {} surfaces, at most {}", j["surfaces"].size(), kMaxSurfaceDatabaseSurfaces));
  SurfaceDatabase db;
  std::set<std::string> names;
  for (std::size_t i = 0; i < j["surfaces"].size(); ++i) {
    const json& s = j["surfaces"][i];
    const std::string at = fmt::format("surfaces[{}]", i);
    try {
      SurfaceEntry e;
      if (!s.contains("name") || !s["name"].is_string() || s["name"].get<std::string>().empty())
        throw std::invalid_argument("field 'name' must be a non-empty string");
      e.name = s["name"].get<std::string>();
      if (!names.insert(e.name).second)
        throw std::invalid_argument(fmt::format("field 'name': '{}' appears twice", e.name));
      e.model.amplitude = Numbers<3>(s, "amplitude", "");
      const auto b = Numbers<4>(s, "basis", "");
      e.model.basis = {b[0], b[1], b[2], b[3]};
      e.sigma = Number(s, "sigma", "");
      if (!(e.sigma > 0.0)) throw std::invalid_argument("field 'sigma' must be > 0");
      const json& src = Field(s, "source", "");
      if (!src.is_string() || (src != "measured" && src != "identified"))
        throw std::invalid_argument("field 'source' must be \"measured\" or \"identified\"");
      e.source = src.get<std::string>();
      const json& n = Field(s, "samples", "");
      if (!n.is_number_unsigned()) throw std::invalid_argument("field 'samples' must be a count");
      e.samples = n.get<std::size_t>();
      const json& d = Field(s, "directions_deg", "");
      if (!d.is_array()) throw std::invalid_argument("field 'directions_deg' must be an array");
      if (d.size() > models::kDirectionBins)
        throw std::invalid_argument(
            fmt::format("field 'directions_deg' has {} directions, at most {} (one per 5-degree bin)", d.size(),
                        models::kDirectionBins));
      for (std::size_t k = 0; k < d.size(); ++k) {
        if (!d[k].is_number() || !std::isfinite(d[k].get<double>()))
          throw std::invalid_argument(fmt::format("field 'directions_deg[{}]' must be a finite number", k));
        e.directions_deg.push_back(d[k].get<double>());
      }
      db.surfaces.push_back(std::move(e));
    } catch (const std::invalid_argument& err) {
      throw io::ModelFileError(fmt::format("{}: {}: {}", name, at, err.what()));
    }
  }
  ValidateSurfaceDatabase(db, name);
  return db;
}

void ValidateSurfaceDatabase(const SurfaceDatabase& db, const std::string& name) {
  if (db.surfaces.size() > kMaxSurfaceDatabaseSurfaces)
    throw io::ModelFileError(fmt::format("{}: field 'surfaces': has {} surfaces, at most {}", name, db.surfaces.size(),
                                         kMaxSurfaceDatabaseSurfaces));
  std::set<std::string> names;
  for (std::size_t i = 0; i < db.surfaces.size(); ++i) {
    const SurfaceEntry& e = db.surfaces[i];
    const std::string at = fmt::format("{}: field 'surfaces[{}]", name, i);
    const auto bad = [&](const std::string& field, const std::string& problem) {
      return io::ModelFileError(fmt::format("{}.{}': {}", at, field, problem));
    };
    CheckModelName(e.name, "surface name", at + ".name'");
    if (!names.insert(e.name).second) throw bad("name", fmt::format("the surface '{}' appears twice", e.name));
    for (std::size_t k = 0; k < 3; ++k)
      if (!std::isfinite(e.model.amplitude[k])) throw bad(fmt::format("amplitude[{}]", k), "must be a finite number");
    const auto& b = e.model.basis;
    for (const double v : {b.order1, b.phase1_degrees, b.order2, b.phase2_degrees})
      if (!std::isfinite(v)) throw bad("basis", "must hold finite numbers");
    if (!(std::isfinite(e.sigma) && e.sigma > 0.0)) throw bad("sigma", "must be a finite number > 0");
    if (e.source != "measured" && e.source != "identified")
      throw bad("source", "must be \"measured\" or \"identified\"");
    if (e.directions_deg.size() > models::kDirectionBins)
      throw bad("directions_deg",
                fmt::format("has {} directions, at most {}", e.directions_deg.size(), models::kDirectionBins));
    for (std::size_t k = 0; k < e.directions_deg.size(); ++k)
      if (!(std::isfinite(e.directions_deg[k]) && e.directions_deg[k] >= 0.0 && e.directions_deg[k] < 360.0))
        throw bad(fmt::format("directions_deg[{}]", k), "must be in [0, 360)");
  }
}

void SaveSurfaceDatabase(const std::filesystem::path& path, const SurfaceDatabase& db) {
  ValidateSurfaceDatabase(db, path.string());  // nothing the loader would refuse is written
  io::WriteModelFile(path, kSurfaceDatabaseKind, ToJson(db));
}

SurfaceDatabase LoadSurfaceDatabase(const std::filesystem::path& path) {
  return SurfaceDatabaseFromJson(io::ReadModelFile(path, kSurfaceDatabaseKind), path.string());
}

std::vector<std::string> DetectorFeatureNames() {
  return {"abs_mean_deviation_rel", "mean_direction_deg", "model_std_rel", "abs_deviation_in_stds"};
}

std::array<double, kDetectorFeatureCount> DetectorFeatures(std::span<const double> alpha, std::span<const double> ke,
                                                           const SurfaceEntry& surface) {
  if (alpha.size() != ke.size() || alpha.empty())
    throw std::invalid_argument("DetectorFeatures: alpha and K_e must be non-empty and of equal size");
  double dev = 0.0, sx = 0.0, sy = 0.0;
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    dev += ke[i] - surface.model.Evaluate(alpha[i]);
    sx += std::cos(alpha[i] * models::kDegreesToRadians);
    sy += std::sin(alpha[i] * models::kDegreesToRadians);
  }
  dev /= static_cast<double>(alpha.size());
  const double direction = models::WrapDegrees(std::atan2(sy, sx) / models::kDegreesToRadians);
  const double level = std::fabs(surface.model.amplitude[0]) > 0.0 ? std::fabs(surface.model.amplitude[0]) : 1.0;
  return {std::fabs(dev) / level, direction, surface.sigma / level, std::fabs(dev) / surface.sigma};
}

UnknownDecision DetectUnknown(const models::train::Classifier& detector, std::span<const double> alpha,
                              std::span<const double> ke, const SurfaceDatabase& db) {
  if (db.surfaces.empty()) throw std::invalid_argument("DetectUnknown: the surface database is empty");
  if (detector.NumClasses() != 2 || detector.Dim() != kDetectorFeatureCount)
    throw std::invalid_argument(
        "DetectUnknown: the detector must be a fitted 2-class model of the 4 detector features");
  UnknownDecision d;
  d.unknown = true;
  std::array<double, 2> p{};
  for (const auto& s : db.surfaces) {
    const auto x = DetectorFeatures(alpha, ke, s);
    const std::int32_t label = detector.PredictProba(x, p);
    d.p_different.push_back(p[kDetectorDifferent]);
    if (label != kDetectorDifferent) d.unknown = false;
  }
  return d;
}

}  // namespace underfoot::pipelines
