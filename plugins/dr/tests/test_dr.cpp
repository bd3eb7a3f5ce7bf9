// Tests of the `dr` encoder: no latent, no metrics, state tag, loading through the registry.
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "dr_encoder.hpp"

using Catch::Matchers::Contains;

namespace {

const bcpo::Registry& registry() {
  static const bcpo::Registry r({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return r;
}

bcpo::EncoderArgs args() {
  bcpo::EncoderArgs a;
  a.observation_dim = 4;
  a.action_dim = 1;
  a.context_space = bcpo::ContextSpace({{.name = "kappa",
                                         .unit = "",
                                         .description = "",
                                         .default_value = 1.0,
                                         .valid = {0.1, 5.0},
                                         .train = {0.75, 2.0},
                                         .ood = {0.5, 2.5},
                                         .extreme = {0.1, 5.0}}});
  a.seed = 3;
  return a;
}

std::shared_ptr<bcpo::Encoder> make(const std::string& yaml) {
  bcpo::ConfigNode root = bcpo::parse_yaml(yaml, "dr.yaml");
  return registry().make_encoder(*root.find("encoder"), args());
}

}  // namespace

TEST_CASE("dr: loads through the registry with no latent and no window", "[dr]") {
  auto enc = make("encoder:\n  name: dr\n");
  CHECK(enc->latent_dim() == 0);
  CHECK(enc->window_length() == 0);
  CHECK_FALSE(enc->trainable());
  CHECK_FALSE(enc->uses_true_context());
}

TEST_CASE("dr: encode gives 0 x B mean and log_std", "[dr]") {
  bcpo::plugins::DrEncoder enc;
  bcpo::WindowBatch windows;
  windows.steps.resize(0, 5);
  windows.mask.resize(0, 5);
  Eigen::MatrixXf contexts = Eigen::MatrixXf::Zero(1, 5);
  Eigen::MatrixXf mean = Eigen::MatrixXf::Ones(3, 3), log_std = Eigen::MatrixXf::Ones(3, 3);
  enc.encode(windows, contexts, mean, log_std);
  CHECK(mean.rows() == 0);
  CHECK(mean.cols() == 5);
  CHECK(log_std.rows() == 0);
  CHECK(log_std.cols() == 5);
  // With no window columns at all the contexts give the batch size.
  enc.encode(bcpo::WindowBatch{}, Eigen::MatrixXf::Zero(1, 7), mean, log_std);
  CHECK(mean.cols() == 7);
  CHECK(log_std.cols() == 7);
}

TEST_CASE("dr: update returns no metrics", "[dr]") {
  auto enc = make("encoder:\n  name: dr\n");
  bcpo::EncoderBatch batch;
  bcpo::Rng rng(1);
  CHECK(enc->update(batch, 0.1, rng).metrics.empty());
}

TEST_CASE("dr: state round-trips and refuses foreign state", "[dr]") {
  auto enc = make("encoder:\n  name: dr\n");
  std::stringstream saved;
  enc->save(saved);
  CHECK_NOTHROW(enc->load(saved));
  std::stringstream foreign("bcpo-oracle-encoder-v1\n");
  CHECK_THROWS_WITH(enc->load(foreign), Contains("not a dr encoder"));
}

TEST_CASE("dr: has no config keys", "[dr]") {
  CHECK_THROWS_WITH(make("encoder:\n  name: dr\n  latent_dim: 2\n"),
                    Contains("dr.yaml:3") && Contains("encoder.latent_dim"));
}
