// Reading a scalar as a boolean, a number or an integer (parse_bool, parse_number,
// parse_integer), as validation and ConfigSection do: quoted scalars are strings.
#include "bcpo/config.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <system_error>

namespace bcpo {

std::optional<bool> parse_bool(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  std::string t = node.text();
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "true" || t == "yes" || t == "on")
    return true;
  if (t == "false" || t == "no" || t == "off")
    return false;
  return std::nullopt;
}

std::optional<double> parse_number(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  std::string t = node.text();
  if (t.empty())
    return std::nullopt;
  std::string lower = t;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const double inf = std::numeric_limits<double>::infinity();
  if (lower == ".inf" || lower == "+.inf")
    return inf;
  if (lower == "-.inf")
    return -inf;
  if (lower == ".nan")
    return std::numeric_limits<double>::quiet_NaN();
  const char* begin = t.data();
  const char* end = t.data() + t.size();
  if (*begin == '+')
    ++begin;
  double value = 0.0;
  auto [ptr, ec] = std::from_chars(begin, end, value, std::chars_format::general);
  if (ec != std::errc() || ptr != end)
    return std::nullopt;
  return value;
}

std::optional<std::int64_t> parse_integer(const ConfigNode& node) {
  if (!node.is_scalar() || node.quoted())
    return std::nullopt;
  const std::string& t = node.text();
  const char* begin = t.data();
  const char* end = t.data() + t.size();
  if (begin != end && *begin == '+')
    ++begin;
  std::int64_t value = 0;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc() && ptr == end)
    return value;
  // Budgets are often written 1e6: accept a number in exponent form that is a whole number.
  if (auto d = parse_number(node);
      d && std::isfinite(*d) && std::floor(*d) == *d && std::fabs(*d) < 9.0e18) {
    return static_cast<std::int64_t>(*d);
  }
  return std::nullopt;
}

}  // namespace bcpo
