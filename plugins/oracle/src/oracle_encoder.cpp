#include "oracle_encoder.hpp"

#include <istream>
#include <ostream>
#include <sstream>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::plugins {

namespace {
constexpr const char* kStateTag = "bcpo-oracle-encoder-v1";
}

OracleEncoder::OracleEncoder(const ContextSpace& space)
    : context_dim_(static_cast<Eigen::Index>(space.size())) {
  for (std::size_t i = 0; i < space.size(); ++i) {
    if (space[i].train.width() > 0)
      rows_.push_back(static_cast<Eigen::Index>(i));
  }
}

void OracleEncoder::encode(const WindowBatch&, const Eigen::MatrixXf& contexts,
                           Eigen::MatrixXf& mean, Eigen::MatrixXf& log_std) {
  if (contexts.rows() != context_dim_) {
    throw ContextError("oracle encoder: contexts have " + std::to_string(contexts.rows()) +
                       " rows, expected the " + std::to_string(context_dim_) + " context features");
  }
  const Eigen::Index batch = contexts.cols();
  const auto dim = static_cast<Eigen::Index>(rows_.size());
  mean.resize(dim, batch);
  for (Eigen::Index r = 0; r < dim; ++r)
    mean.row(r) = contexts.row(rows_[static_cast<std::size_t>(r)]);
  log_std.setConstant(dim, batch, kLogStd);
}

// No parameters; the tag and the latent layout make loading another encoder's state an error.
void OracleEncoder::save(std::ostream& out) const {
  out << kStateTag << '\n' << context_dim_ << ' ' << rows_.size();
  for (const Eigen::Index r : rows_)
    out << ' ' << r;
  out << '\n';
}

void OracleEncoder::load(std::istream& in) {
  std::string tag;
  std::getline(in, tag);
  if (tag != kStateTag) {
    throw Error("oracle encoder: the saved state is not an oracle encoder's (found '" + tag + "')");
  }
  std::string line;
  std::getline(in, line);
  std::ostringstream expected;
  expected << context_dim_ << ' ' << rows_.size();
  for (const Eigen::Index r : rows_)
    expected << ' ' << r;
  if (line != expected.str()) {
    throw Error("oracle encoder: the saved state is for another context layout (context dim, " +
                std::string("latent dim, rows: '") + line + "', this run: '" + expected.str() +
                "')");
  }
}

}  // namespace bcpo::plugins
