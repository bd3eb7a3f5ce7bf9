#pragma once
// What the parts of the config code (core/src/config_*.cpp) share: the nesting limit and its
// message, a section's `_replace_` key removed, and lists joined for messages. Internal to
// libbcpo_core: not installed, and hidden from the library's exported symbols.
#include <string>
#include <vector>

#include "bcpo/config.hpp"

// Hidden: the helpers stay out of libbcpo_core's exported symbols, as when they were local to one
// file (their definitions inherit the visibility of these declarations).
#pragma GCC visibility push(hidden)
namespace bcpo::config_detail {

// A config nests at most this deep. Real ones nest four or five levels; the limit keeps every
// recursive walk over a config (merge, emit, destruction) far from the end of the stack.
inline constexpr int kMaxConfigDepth = 64;

// "WHERE: nested more than 64 levels deep; ..." (config_parse.cpp).
std::string too_deep(const std::string& where);
// Levels below `node`: 0 for a scalar, 1 for a list of scalars.
int depth_of(const ConfigNode& node);

// `map` without its `_replace_` key, once the key has done its work (config_compose.cpp).
ConfigNode without_replace_key(ConfigNode map);

// "a, b, c", or "(none)" for an empty list (config_schema.cpp).
std::string join_or_none(const std::vector<std::string>& items);

}  // namespace bcpo::config_detail
#pragma GCC visibility pop
