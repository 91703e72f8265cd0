#pragma once
/// The one rule for names that come from data: class (surface) names, stream names, channel names,
/// from recipes, folder names and model files (docs/formats.md, "Names"). Such a name may become
/// part of a path (`{class}/run.csv`), a JSON key, a CSV field or HTML text, so it is checked once,
/// when it is read, before any use:
///   - 1 to kMaxNameBytes bytes;
///   - no path separator ('/' or '\\') and no "..";
///   - no control character (bytes 0x00-0x1f and 0x7f);
///   - no leading or trailing space;
///   - valid UTF-8 (names are written into JSON and HTML).
/// Everything else (UTF-8 letters, spaces inside, punctuation) is allowed; the writers for CSV,
/// JSON and HTML quote and escape what they write.
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace underfoot::io {

inline constexpr std::size_t kMaxNameBytes = 128;

/// True when `s` is well-formed UTF-8 (no overlong forms, no surrogates, at most U+10FFFF).
bool IsValidUtf8(std::string_view s);

/// `text` with every byte of an ill-formed UTF-8 sequence replaced by '?' (informational text such
/// as a training source path, which must not stop a model from being written).
std::string ValidUtf8Text(std::string_view text);

/// Why `name` breaks the rule, or nullopt when it is a valid name.
std::optional<std::string> NameProblem(std::string_view name);

/// Thrown by CheckName; what() names the place, the kind of name and why.
class NameError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Throws NameError "<where>: <what> '<shown name>' <reason>" (the name shown with ShownText, so a
/// control character cannot reach the terminal). `what` is e.g. "class name", `where` e.g.
/// "recipes/my.toml:12" or "model.model".
void CheckName(std::string_view name, std::string_view what, std::string_view where);

/// One field of a CSV file (RFC 4180): written as is when it holds no comma, quote, CR or LF and no
/// leading or trailing space; else in double quotes with every quote doubled. The one CSV quoting
/// rule for every CSV Underfoot writes.
std::string CsvField(std::string_view text);

}  // namespace underfoot::io
