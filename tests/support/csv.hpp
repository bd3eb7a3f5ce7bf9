#pragma once
// Reading the CSV files runs write (metrics.csv, eval.csv, embedding.csv) in tests: plain
// comma-separated cells, no quoting; a trailing comma is an empty last cell.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace bcpo::test {

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ','))
    cells.push_back(cell);
  if (!line.empty() && line.back() == ',')
    cells.emplace_back();
  return cells;
}

// Every line's cells, the header first.
inline std::vector<std::vector<std::string>> read_csv_rows(const std::filesystem::path& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    rows.push_back(split_csv_line(line));
  return rows;
}

}  // namespace bcpo::test
