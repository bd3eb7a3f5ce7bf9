#include "checkpoint_io.hpp"

namespace bcpo::checkpoint_io {

void save_rng(nn::ArchiveWriter& out, const std::string& name, const Rng& rng) {
  const Rng::State s = rng.state();
  for (std::size_t i = 0; i < s.words.size(); ++i)
    out.add_integer(name + ".w" + std::to_string(i), static_cast<std::int64_t>(s.words[i]));
  out.add_integer(name + ".has_normal", s.has_cached_normal ? 1 : 0);
  out.add_number(name + ".normal", s.cached_normal);
}

void load_rng(const nn::ArchiveReader& in, const std::string& name, Rng& rng) {
  Rng::State s;
  for (std::size_t i = 0; i < s.words.size(); ++i)
    s.words[i] = static_cast<std::uint64_t>(in.integer(name + ".w" + std::to_string(i)));
  s.has_cached_normal = in.integer(name + ".has_normal") != 0;
  s.cached_normal = in.number(name + ".normal");
  rng.set_state(s);
}

std::string join_lines(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items)
    out += item + '\n';
  return out;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string line;
  while (std::getline(in, line))
    out.push_back(line);
  return out;
}

nn::Matrix<double> column(const std::vector<double>& values) {
  nn::Matrix<double> m(static_cast<Eigen::Index>(values.size()), 1);
  for (std::size_t i = 0; i < values.size(); ++i)
    m(static_cast<Eigen::Index>(i), 0) = values[i];
  return m;
}

std::vector<double> read_column(const nn::ArchiveReader& in, const std::string& name) {
  const auto [rows, cols] = in.shape(name);
  nn::Matrix<double> m(rows, cols);
  in.get(name, m);
  return std::vector<double>(m.data(), m.data() + m.size());
}

}  // namespace bcpo::checkpoint_io
