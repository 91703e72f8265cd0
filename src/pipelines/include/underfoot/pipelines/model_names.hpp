#pragma once
/// The names a model file holds (surface / class names) under the one rule for names from data
/// (io/names.hpp, which includes valid UTF-8: a model's payload is UTF-8 JSON, so a name that is
/// not would make the writer fail after training). Used by every model kind's validation function
/// (ValidateFootForceModel, ValidateImpactPadModel, the wheel-energy model and surface database).
#include <fmt/format.h>

#include <cstddef>
#include <string>
#include <string_view>

#include "underfoot/io/model_file.hpp"
#include "underfoot/io/names.hpp"

namespace underfoot::pipelines {

using io::IsValidUtf8;
using io::ValidUtf8Text;

/// io::CheckName (which includes valid UTF-8); throws io::ModelFileError "<where>: <what> '<name>' <reason>".
inline void CheckModelName(std::string_view name, std::string_view what, std::string_view where) {
  try {
    io::CheckName(name, what, where);
  } catch (const io::NameError& e) {
    throw io::ModelFileError(e.what());
  }
}

}  // namespace underfoot::pipelines
