#pragma once
// Test support: damaging saved states on purpose, to check that loads refuse them.
#include <functional>
#include <sstream>
#include <string>

#include "bcpo/nn/serialize.hpp"

namespace bcpo::test {

// Rewrites an archive (float32 tensors and integers) without the records for which `drop` is
// true: a state that is well formed but incomplete.
inline std::string rewrite_without(const std::string& bytes,
                                   const std::function<bool(const std::string&)>& drop) {
  std::istringstream in(bytes);
  const auto r = bcpo::nn::ArchiveReader::read(in, "saved");
  bcpo::nn::ArchiveWriter w;
  for (const auto& name : r.names()) {
    if (drop(name))
      continue;
    if (r.check(name, bcpo::nn::kInt64Record, 1, 1).empty()) {
      w.add_integer(name, r.integer(name));
    } else {
      const auto [rows, cols] = r.shape(name);
      bcpo::nn::Matrix<float> m(rows, cols);
      r.get(name, m);
      w.add(name, m);
    }
  }
  std::ostringstream out;
  w.write(out);
  return out.str();
}

}  // namespace bcpo::test
