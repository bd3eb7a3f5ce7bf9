#pragma once
// What the trainer's parts share to write their pieces of a checkpoint (bcpo/nn/serialize.hpp's
// archive): random streams, columns of numbers, lists of lines, a plugin's save() bytes. Internal
// to libbcpo_algorithms.
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::checkpoint_io {

void save_rng(nn::ArchiveWriter& out, const std::string& name, const Rng& rng);
void load_rng(const nn::ArchiveReader& in, const std::string& name, Rng& rng);

// Lines joined with (and split on) newlines.
std::string join_lines(const std::vector<std::string>& items);
std::vector<std::string> split_lines(const std::string& text);

nn::Matrix<double> column(const std::vector<double>& values);
std::vector<double> read_column(const nn::ArchiveReader& in, const std::string& name);

template <class T>
std::string state_of(const T& component) {
  std::ostringstream out;
  component.save(out);
  return out.str();
}

// Loads `bytes` into `component`; a failure names `file` and the part.
template <class T>
void restore(T& component, const std::string& bytes, const std::string& what,
             const std::filesystem::path& file) {
  std::istringstream in(bytes);
  try {
    component.load(in);
  } catch (const std::exception& e) {
    throw Error(file.string() + ": the " + what + " state does not fit this run: " + e.what());
  }
}

}  // namespace bcpo::checkpoint_io
