#pragma once
/// The offending text quoted in an input error message: at most 40 bytes, every byte outside
/// printable ASCII written as \xNN, "..." when cut, so a noisy serial line or a binary file cannot
/// send control sequences to the terminal. Shared by every reader in io/.
#include <string>
#include <string_view>

namespace underfoot::io {

std::string ShownText(std::string_view s);

}  // namespace underfoot::io
