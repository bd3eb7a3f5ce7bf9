#pragma once
// Named scalar diagnostics returned by updates (losses, entropies, mutual-information estimates).
#include <span>
#include <string_view>
#include <vector>

namespace bcpo {

struct Metric {
  std::string_view name;  // points at a string literal or other storage owned by the reporter
  double value = 0.0;
};

using MetricsView = std::span<const Metric>;

}  // namespace bcpo
