#pragma once
// Small text helpers for messages.
#include <string>
#include <vector>

namespace bcpo {

// "a, b, c" (items joined by `separator`); "" for none.
inline std::string join(const std::vector<std::string>& items,
                        const std::string& separator = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i)
    out += (i == 0 ? "" : separator) + items[i];
  return out;
}

}  // namespace bcpo
