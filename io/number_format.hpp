#pragma once
// Locale-independent number text: shortest round-trip output and strict full-field parsing.

#include <optional>
#include <string>
#include <string_view>

namespace bomhe::io {

// Shortest decimal text that reads back to the same double ("nan", "inf", "-inf" for non-finite).
std::string format_number(double v);

// The whole of `text` as a double (a leading '+' allowed; "nan"/"inf" in any case). Empty optional
// when the text is not exactly one number or is out of range.
std::optional<double> parse_number(std::string_view text);

// Surrounding blanks (space, tab) removed.
std::string_view trim(std::string_view s);

}  // namespace bomhe::io
