#include "underfoot/io/classifier_file.hpp"

#include <fmt/format.h>

#include <new>
#include <stdexcept>
#include <string_view>
#include <unordered_set>

#include "underfoot/io/model_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {
namespace {

using json = nlohmann::json;
using models::train::Classifier;

constexpr const char* kClassNamesField = "class_names";
constexpr const char* kFeatureNamesField = "feature_names";

[[noreturn]] void Bad(const std::string& message) { throw std::invalid_argument("classifier payload: " + message); }

// One optional name list of a classifier payload (ClassifierNames): absent -> empty; present ->
// exactly `expected` strings, each a valid name (io::CheckName), none twice.
std::vector<std::string> GetNames(const json& payload, const char* field, std::size_t expected,
                                  std::string_view counted, std::string_view what) {
  const auto it = payload.find(field);
  if (it == payload.end()) return {};
  if (!it->is_array()) Bad(fmt::format("field '{}' must be an array of names, found a {}", field, it->type_name()));
  if (it->size() != expected)
    Bad(fmt::format("field '{}' has {} names, the model has {} {}", field, it->size(), expected, counted));
  std::vector<std::string> names;
  names.reserve(expected);
  std::unordered_set<std::string_view> seen;
  seen.reserve(expected);
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& v = (*it)[i];
    if (!v.is_string()) Bad(fmt::format("{}[{}] must be a string, found a {}", field, i, v.type_name()));
    const auto& name = v.get_ref<const std::string&>();
    CheckName(name, what, fmt::format("classifier payload: {}[{}]", field, i));
    if (!seen.insert(name).second) Bad(fmt::format("{}[{}]: {} '{}' is given twice", field, i, what, ShownText(name)));
    names.push_back(name);
  }
  return names;
}

ClassifierNames GetClassifierNames(const json& payload, const Classifier& c) {
  return {GetNames(payload, kClassNamesField, c.NumClasses(), "classes", "class name"),
          GetNames(payload, kFeatureNamesField, c.Dim(), "features", "feature name")};
}

}  // namespace

std::unique_ptr<Classifier> ClassifierFromPayload(const json& payload, const std::string& name) {
  try {
    auto c = models::train::ClassifierFromJson(payload);
    GetClassifierNames(payload, *c);  // the optional names are checked with the model
    return c;
  } catch (const std::invalid_argument& e) {
    throw ModelFileError(fmt::format("{}: {}", name, e.what()));
  } catch (const json::exception& e) {
    throw ModelFileError(fmt::format("{}: malformed payload: {}", name, e.what()));
  } catch (const std::bad_alloc&) {
    // The bounds of the models' loaders keep a model file's counts from asking for memory it does
    // not hold; this is the last net (e.g. a booster whose own format asks for more than the
    // machine has).
    throw ModelFileError(fmt::format("{}: the model needs more memory than is available", name));
  }
}

void SaveClassifier(const std::filesystem::path& path, const Classifier& classifier, const ClassifierNames& names) {
  if (classifier.Dim() == 0) {
    throw std::logic_error(
        fmt::format("SaveClassifier({}): the {} model is not fitted", path.string(), classifier.Kind()));
  }
  json payload = classifier.ToJson();
  if (!names.classes.empty()) payload[kClassNamesField] = names.classes;
  if (!names.features.empty()) payload[kFeatureNamesField] = names.features;
  // What the loader would refuse is not written: the payload passes the loader's own checks first.
  ClassifierFromPayload(payload, path.string());
  WriteModelFile(path, "classifier", payload);
}

std::unique_ptr<Classifier> LoadClassifier(const std::filesystem::path& path) {
  return std::move(LoadNamedClassifier(path).classifier);
}

NamedClassifier LoadNamedClassifier(const std::filesystem::path& path) {
  const json payload = ReadModelFile(path, "classifier");
  NamedClassifier out;
  out.classifier = ClassifierFromPayload(payload, path.string());
  out.names = GetClassifierNames(payload, *out.classifier);  // checked by the loader above
  return out;
}

}  // namespace underfoot::io
