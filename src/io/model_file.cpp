#include "underfoot/io/model_file.hpp"

#include <fmt/format.h>

#include <charconv>
#include <string_view>
#include <vector>

#include "underfoot/io/crc32.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {
namespace {

constexpr std::string_view kMagic = "UNDERFOOT-MODEL";

// The header's fields, split at single spaces: the writer puts exactly one between fields, so any
// other spacing is damage (a tab or a doubled space from a flipped byte would otherwise read back
// as the same header).
std::vector<std::string> SplitSpaces(const std::string& line) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto space = line.find(' ', start);
    parts.push_back(line.substr(start, space == std::string::npos ? std::string::npos : space - start));
    if (space == std::string::npos) break;
    start = space + 1;
  }
  return parts;
}

}  // namespace

void WriteModelFile(const std::filesystem::path& path, const std::string& kind, const nlohmann::json& payload) {
  const std::string body = payload.dump(1);
  // Atomic: the old model stays until the new one is complete and on disk (output_file.hpp).
  WriteFileAtomically(
      path, fmt::format("{} {} {} {} {:08x}\n", kMagic, kModelFormatVersion, kind, body.size(), Crc32(body)) + body);
}

nlohmann::json ReadModelFile(const std::filesystem::path& path, const std::string& expected_kind) {
  return ParseModelFile(ReadInputFileAs<ModelFileError>(path, kModelFileLimits), expected_kind, path.string());
}

std::string ReadModelFileKind(const std::filesystem::path& path) {
  // Only the header line, and at most kMaxHeaderBytes of it: `-m /dev/zero` reads 256 bytes.
  constexpr std::size_t kMaxHeaderBytes = 256;
  std::string line;
  try {
    line = ReadInputHead(path, kMaxHeaderBytes);
  } catch (const InputFileError& e) {
    throw ModelFileError(e.what());
  }
  const bool complete = !line.empty() && line.back() == '\n';
  if (complete) line.pop_back();
  if (!complete || line.compare(0, kMagic.size(), kMagic) != 0) {
    throw ModelFileError(
        fmt::format("{}: not an Underfoot model file (the first line must start with '{}')", path.string(), kMagic));
  }
  const auto parts = SplitSpaces(line);
  if (parts.size() != 5) {
    throw ModelFileError(fmt::format("{}: line 1: damaged header, expected '{} <version> <kind> <bytes> <crc32>'",
                                     path.string(), kMagic));
  }
  return parts[2];
}

nlohmann::json ParseModelFile(const std::string& image, const std::string& expected_kind, const std::string& name) {
  const auto newline = image.find('\n');
  if (newline == std::string::npos || image.compare(0, kMagic.size(), kMagic) != 0) {
    throw ModelFileError(
        fmt::format("{}: not an Underfoot model file (the first line must start with '{}')", name, kMagic));
  }
  const auto parts = SplitSpaces(image.substr(0, newline));
  if (parts.size() != 5) {
    throw ModelFileError(
        fmt::format("{}: line 1: damaged header, expected '{} <version> <kind> <bytes> <crc32>'", name, kMagic));
  }
  int version = 0;
  if (parts[0] != kMagic) {
    throw ModelFileError(
        fmt::format("{}: not an Underfoot model file (the first line must start with '{} ')", name, kMagic));
  }
  if (!ParseDecimalText(parts[1], version) || version < 1) {
    throw ModelFileError(
        fmt::format("{}: line 1: format version '{}' is not a positive integer", name, ShownText(parts[1])));
  }
  if (version > kModelFormatVersion) {
    throw ModelFileError(
        fmt::format("{}: model format version {} is newer than this build of underfoot understands (up to {}); "
                    "upgrade underfoot to read it",
                    name, version, kModelFormatVersion));
  }
  if (parts[2] != expected_kind) {
    throw ModelFileError(
        fmt::format("{}: this is a '{}' model, expected a '{}' model", name, ShownText(parts[2]), expected_kind));
  }
  std::size_t bytes = 0;
  std::uint32_t crc = 0;
  if (!ParseDecimalText(parts[3], bytes)) {
    throw ModelFileError(
        fmt::format("{}: line 1: payload size '{}' is not a decimal number", name, ShownText(parts[3])));
  }
  if (!ParseCrcText(parts[4], crc)) {
    throw ModelFileError(
        fmt::format("{}: line 1: checksum '{}' is not 8 lowercase hex digits", name, ShownText(parts[4])));
  }
  const std::string_view body = std::string_view(image).substr(newline + 1);  // not copied: a model may be large
  if (body.size() < bytes) {
    throw ModelFileError(
        fmt::format("{}: truncated: the header promises {} payload bytes, the file has {}", name, bytes, body.size()));
  }
  if (body.size() > bytes) {
    throw ModelFileError(fmt::format("{}: {} unexpected bytes after the {}-byte payload (damaged or edited file)", name,
                                     body.size() - bytes, bytes));
  }
  const std::uint32_t actual = Crc32(body);
  if (actual != crc) {
    throw ModelFileError(fmt::format(
        "{}: checksum mismatch (header {:08x}, payload {:08x}): the file is damaged or was edited", name, crc, actual));
  }
  // nlohmann's parser stops at a NUL byte as at the end of the input: what followed it would be
  // ignored, so the payload would not be exactly the JSON it holds.
  if (const auto nul = body.find('\0'); nul != std::string::npos) {
    throw ModelFileError(fmt::format("{}: payload is not valid JSON: a NUL byte at payload offset {}", name, nul));
  }
  // Payloads nest a few levels. A much deeper one is refused here, before a loader's recursive
  // dump() (in its error messages) or copy of it can exhaust the stack.
  constexpr int kMaxDepth = 64;
  const auto limit_depth = [&](int depth, nlohmann::json::parse_event_t event, const nlohmann::json&) {
    using Event = nlohmann::json::parse_event_t;
    if ((event == Event::object_start || event == Event::array_start) && depth >= kMaxDepth) {
      throw ModelFileError(fmt::format("{}: payload nested more than {} levels deep", name, kMaxDepth));
    }
    return true;
  };
  try {
    return nlohmann::json::parse(body.begin(), body.end(), limit_depth);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number like 1e400
    throw ModelFileError(fmt::format("{}: payload is not valid JSON: {}", name, e.what()));
  }
}

}  // namespace underfoot::io
