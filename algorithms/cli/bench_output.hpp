#pragma once
// Printing benchmark figures: `key: value` lines, or one JSON object.
#include <fmt/core.h>

#include "bench.hpp"
#include "output.hpp"

namespace bcpo::cli {

inline void print_figures(const bench::Figures& figures, bool json) {
  if (json) {
    fmt::print("{{");
    for (std::size_t i = 0; i < figures.size(); ++i) {
      fmt::print("{}{}: {}", i ? ", " : "", json_string(figures[i].first), figures[i].second);
    }
    fmt::print("}}\n");
    return;
  }
  for (const auto& [key, value] : figures)
    fmt::print("{}: {:.6g}\n", key, value);
}

}  // namespace bcpo::cli
