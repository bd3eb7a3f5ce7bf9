#pragma once
// What the bench commands share: printing figures (`key: value` lines, or one JSON object) and
// reading a --hidden list of widths.
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "command.hpp"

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

// "256,256" -> {256, 256}; empty, with the reason in *problem, when a width is not a positive
// integer.
inline std::vector<int> parse_hidden_widths(const std::string& text, std::string* problem) {
  std::vector<int> out;
  std::stringstream parts(text);
  for (std::string item; std::getline(parts, item, ',');) {
    std::size_t used = 0;
    int width = 0;
    try {
      width = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || width < 1) {
      *problem = "'" + item + "' is not a positive width (expected e.g. 256,256)";
      return {};
    }
    out.push_back(width);
  }
  if (out.empty())
    *problem = "no widths given (expected e.g. 256,256)";
  return out;
}

// The check of a --hidden option, at parse time (a usage error, exit code 2).
inline CLI::Validator hidden_widths() {
  return CLI::Validator(
      [](const std::string& value) {
        std::string problem;
        parse_hidden_widths(value, &problem);
        return problem;
      },
      "WIDTHS");
}

}  // namespace bcpo::cli
