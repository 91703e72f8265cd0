#pragma once
/// A classifier as a model file of kind "classifier" (docs/formats.md), and a classifier payload
/// read from a model file (a field of a setup's or a recipe's model): the models layer validates the
/// model itself (models::train::ClassifierFromJson); this layer adds the names the file keeps and
/// names the file in every refusal.
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "underfoot/models/train/classifier.hpp"

namespace underfoot::io {

/// Names a model file of kind "classifier" may keep beside the model (docs/python.md): the optional
/// payload fields "class_names" (one per class, class 0 first) and "feature_names" (one per feature
/// of a row). An empty list means the field is absent: files without them (every file written
/// before they existed) load as before. When present, a list has exactly NumClasses() / Dim()
/// names, each passing io::CheckName, none twice; the loader refuses anything else.
struct ClassifierNames {
  std::vector<std::string> classes;
  std::vector<std::string> features;

  bool operator==(const ClassifierNames&) const = default;
};

/// A classifier with the names its model file keeps.
struct NamedClassifier {
  std::unique_ptr<models::train::Classifier> classifier;
  ClassifierNames names;
};

/// A fitted classifier from a payload read from `name` (a model file, or a field of one): the
/// model's checks (models::train::ClassifierFromJson) and those of the optional names; every
/// refusal is an io::ModelFileError "name: <type> payload: field ...", a std::bad_alloc included.
std::unique_ptr<models::train::Classifier> ClassifierFromPayload(const nlohmann::json& payload,
                                                                 const std::string& name);

/// Writes a fitted classifier as a model file of kind "classifier", after the loader's checks on
/// its payload (nothing the loader would refuse is written), with `names` (empty lists are not
/// written). Throws std::logic_error if it is not fitted, io::ModelFileError naming the file for a
/// refused payload or names, io::OutputFileError on I/O failure.
void SaveClassifier(const std::filesystem::path& path, const models::train::Classifier& classifier,
                    const ClassifierNames& names = {});

/// Reads a model file written by SaveClassifier. Throws io::ModelFileError naming the file and
/// the problem (envelope damage, or the payload field that is missing or out of range, names
/// included).
std::unique_ptr<models::train::Classifier> LoadClassifier(const std::filesystem::path& path);

/// The same, with the names the file keeps (empty lists when it keeps none).
NamedClassifier LoadNamedClassifier(const std::filesystem::path& path);

}  // namespace underfoot::io
