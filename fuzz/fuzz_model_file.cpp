// libFuzzer target: the model-file envelope (io::ParseModelFile) and the payload loader of every
// model kind (docs/fuzzing.md).
//
// Input: byte 0 chooses the kind ((byte0 >> 1) % 5: foot_force, impact_pad, wheel_energy,
// surface_db, classifier) and the mode (byte0 & 1):
//   0  the rest is a whole model file image: ParseModelFile, then the kind's loader if it passed;
//   1  the rest is a payload: it is wrapped in a valid envelope (size and CRC-32 computed with
//      io::Crc32) so that mutations reach the JSON loaders, which a random change almost never does
//      through the checksum.
// Checked: the envelope and the loaders refuse only with their documented exceptions (model-file
// problems: io::ModelFileError; ClassifierFromJson: std::invalid_argument or a JSON error, which
// LoadClassifier turns into ModelFileError); a valid envelope around valid JSON is never refused;
// JSON nested more than 64 levels is refused; a model a loader accepts is usable (the recognizer or the classifier runs
// on it, its label is a class), and it saves and loads back to the same payload. An xgboost classifier's booster
// reaches libxgboost only through the bounded check of xgboost_model_check.hpp.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/io/crc32.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/wheel_energy_csv.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/wheel_energy_core.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"

namespace {

using namespace underfoot;
using nlohmann::json;

constexpr std::array<const char*, 5> kKinds = {pipelines::kFootForceModelKind, pipelines::kImpactPadModelKind,
                                               pipelines::kWheelEnergyModelKind, pipelines::kSurfaceDatabaseKind,
                                               "classifier"};

// The most arrays and objects open at once in JSON text (brackets inside strings not counted).
std::size_t NestingDepth(std::string_view text) {
  std::size_t open = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++open);
    } else if ((c == ']' || c == '}') && open > 0) {
      --open;
    }
  }
  return deepest;
}

// Whether the text is JSON (nlohmann's parser would also take the text before a NUL byte).
bool ParsesAsJson(const std::string& text) {
  if (text.find('\0') != std::string::npos) return false;
  try {
    (void)json::parse(text);
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

// What a model's payload becomes after SaveX -> LoadX: the text WriteModelFile writes, parsed back.
json SavedAndRead(const json& payload) { return json::parse(payload.dump(1)); }

// A classifier the loader accepted answers a query with a label in 0..NumClasses()-1.
void Query(const models::train::Classifier& c) {
  UNDERFOOT_FUZZ_CHECK(c.Dim() > 0 && c.NumClasses() > 0);
  const std::size_t dim = std::min<std::size_t>(c.Dim(), 1 << 16);
  if (dim != c.Dim()) return;
  std::vector<double> x(dim);
  for (std::size_t i = 0; i < dim; ++i) x[i] = 0.25 * static_cast<double>(i % 7) - 0.5;
  std::vector<double> p(c.NumClasses());
  const std::int32_t label = c.PredictProba(x, p);
  UNDERFOOT_FUZZ_CHECK(label >= 0 && static_cast<std::size_t>(label) < c.NumClasses());
  UNDERFOOT_FUZZ_CHECK(c.Predict(x) == label);
}

void FootForce(const json& payload) {
  pipelines::FootForceModel m;
  try {
    m = pipelines::FootForceModelFromJson(payload, "fuzz.model");
  } catch (const io::ModelFileError&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(m.references.size() == m.descriptors.size());
  pipelines::FootForceRecognizer recognizer(m);
  // A few strides of an alternating gait: both feet in and out of contact.
  const std::size_t period = std::clamp<std::size_t>(m.features.segmenter.fixed_stride_samples, 4, 1024);
  const auto high = static_cast<std::int32_t>(std::clamp(m.features.adc_max, 0.0, 1023.0));
  for (std::size_t t = 0; t < 6 * period; ++t) {
    const bool left_down = (t % period) < period / 2;
    const auto r = recognizer.Step(left_down ? high : 0, left_down ? 0 : high);
    if (r) {
      UNDERFOOT_FUZZ_CHECK(r->label >= 0 && static_cast<std::size_t>(r->label) < m.classes.size());
      UNDERFOOT_FUZZ_CHECK(r->probabilities.size() == m.classes.size());
    }
  }
  const json again = SavedAndRead(pipelines::FootForceModelToJson(m));
  UNDERFOOT_FUZZ_CHECK(pipelines::FootForceModelToJson(pipelines::FootForceModelFromJson(again, "again.model")) ==
                       again);
}

void ImpactPad(const json& payload) {
  pipelines::ImpactPadModel m;
  try {
    m = pipelines::ImpactPadModelFromJson(payload, "fuzz.model");
  } catch (const io::ModelFileError&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(m.classifier != nullptr && m.classifier->NumClasses() == m.classes.size());
  Query(*m.classifier);
  const json again = SavedAndRead(pipelines::ImpactPadModelToJson(m));
  UNDERFOOT_FUZZ_CHECK(pipelines::ImpactPadModelToJson(pipelines::ImpactPadModelFromJson(again, "again.model")) ==
                       again);
}

void WheelEnergy(const json& payload) {
  pipelines::WheelEnergyModel m;
  try {
    m = pipelines::WheelEnergyModelFromJson(payload, "fuzz.model");
  } catch (const io::ModelFileError&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(m.detector != nullptr);
  Query(*m.detector);
  (void)m.SettleFrames();
  (void)m.SamplesPerDirection();
  pipelines::WheelEnergyRecognizer recognizer(m);
  io::WheelEnergyCsvFrame f;
  for (int i = 0; i < 12; ++i) {
    f.time_s = i / m.FrameRate();
    for (std::size_t w = 0; w < io::kWheelEnergyMotorCount; ++w) {
      f.current_a[w] = 0.3 + 0.1 * static_cast<double>(w);
      f.speed_rad_s[w] = f.setpoint_rad_s[w] = i < 2 ? 0.0 : 5.0 - static_cast<double>(w);
    }
    f.set_vx_m_s = i < 2 ? 0.0 : 0.2;
    recognizer.Step(f);
  }
  const json again = SavedAndRead(pipelines::WheelEnergyModelToJson(m));
  UNDERFOOT_FUZZ_CHECK(pipelines::WheelEnergyModelToJson(pipelines::WheelEnergyModelFromJson(again, "again.model")) ==
                       again);
}

void SurfaceDb(const json& payload) {
  pipelines::SurfaceDatabase db;
  try {
    db = pipelines::SurfaceDatabaseFromJson(payload, "fuzz.model");
  } catch (const io::ModelFileError&) {
    return;
  }
  for (std::size_t i = 0; i < db.surfaces.size(); ++i) {
    UNDERFOOT_FUZZ_CHECK(!db.surfaces[i].name.empty());
    UNDERFOOT_FUZZ_CHECK(db.Find(db.surfaces[i].name) == static_cast<int>(i));  // names are unique
    UNDERFOOT_FUZZ_CHECK(db.surfaces[i].sigma > 0.0);
  }
  UNDERFOOT_FUZZ_CHECK(pipelines::SurfaceDatabaseFromJson(SavedAndRead(pipelines::ToJson(db)), "again.model") == db);
}

void Classifier(const json& payload) {
  std::unique_ptr<models::train::Classifier> c;
  try {
    c = models::train::ClassifierFromJson(payload);
  } catch (const std::invalid_argument&) {
    return;
  } catch (const json::exception&) {
    return;
  }
  Query(*c);
  const json again = SavedAndRead(c->ToJson());
  UNDERFOOT_FUZZ_CHECK(models::train::ClassifierFromJson(again)->ToJson() == again);
}

void Load(std::size_t kind, const json& payload) {
  switch (kind) {
    case 0:
      FootForce(payload);
      break;
    case 1:
      ImpactPad(payload);
      break;
    case 2:
      WheelEnergy(payload);
      break;
    case 3:
      SurfaceDb(payload);
      break;
    default:
      Classifier(payload);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool wrap = (data[0] & 1U) != 0;
  const std::size_t kind = (data[0] >> 1U) % kKinds.size();
  const std::string rest(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string image;
  if (wrap) {
    image = fmt::format("UNDERFOOT-MODEL {} {} {} {:08x}\n", io::kModelFormatVersion, kKinds[kind], rest.size(),
                        io::Crc32(rest));
    image += rest;
  }
  json payload;
  try {
    payload = io::ParseModelFile(wrap ? image : rest, kKinds[kind], "fuzz.model");
  } catch (const io::ModelFileError&) {
    // A correct envelope is refused only for its payload not being JSON or nesting too deep.
    if (wrap) UNDERFOOT_FUZZ_CHECK(!ParsesAsJson(rest) || NestingDepth(rest) > 64);
    return 0;
  }
  if (wrap) UNDERFOOT_FUZZ_CHECK(NestingDepth(rest) <= 64);
  Load(kind, payload);
  return 0;
}
