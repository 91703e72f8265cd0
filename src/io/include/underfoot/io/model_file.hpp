#pragma once
/// The Underfoot model file: a versioned, checksummed envelope around a JSON payload
/// (docs/formats.md). Line 1 is the header
///   UNDERFOOT-MODEL <format_version> <kind> <payload_bytes> <crc32 hex, 8 digits>
/// and the payload (UTF-8 JSON, exactly payload_bytes bytes) follows. Reading refuses, with a
/// message naming the file: a missing or wrong magic, a format version newer than this build
/// understands, a different model kind, a truncated or extended payload, a checksum mismatch
/// (a damaged or hand-edited file), JSON that does not parse and JSON nested more than 64 levels.
/// A model file is read within the bounds of io::kModelFileLimits (io/input_file.hpp, 256 MiB;
/// docs/formats.md "Bounds"), refused before it is read if larger.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace underfoot::io {

inline constexpr int kModelFormatVersion = 1;

/// Thrown for every model-file problem; what() names the file and the problem.
class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes the envelope; kind is a single word such as "foot_force".
void WriteModelFile(const std::filesystem::path& path, const std::string& kind, const nlohmann::json& payload);

/// Reads and verifies the envelope and returns the payload.
nlohmann::json ReadModelFile(const std::filesystem::path& path, const std::string& expected_kind);

/// The kind named by a model file's header (to choose the loader), without reading the payload.
/// Throws ModelFileError naming the file if it cannot be opened or has no Underfoot header.
std::string ReadModelFileKind(const std::filesystem::path& path);

/// The same checks on an in-memory file image; `name` is used in messages.
nlohmann::json ParseModelFile(const std::string& image, const std::string& expected_kind, const std::string& name);

}  // namespace underfoot::io
