#include "dr_encoder.hpp"

#include <algorithm>
#include <istream>
#include <ostream>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::plugins {

namespace {
constexpr const char* kStateTag = "bcpo-dr-encoder-v1";
}

void DrEncoder::encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts,
                       Eigen::MatrixXf& mean, Eigen::MatrixXf& log_std) {
  const Eigen::Index batch = std::max(windows.size(), contexts.cols());
  mean.resize(0, batch);
  log_std.resize(0, batch);
}

void DrEncoder::save(std::ostream& out) const {
  out << kStateTag << '\n';
}

void DrEncoder::load(std::istream& in) {
  std::string tag;
  std::getline(in, tag);
  if (tag != kStateTag) {
    throw Error("dr encoder: the saved state is not a dr encoder's (found '" + tag + "')");
  }
}

}  // namespace bcpo::plugins
