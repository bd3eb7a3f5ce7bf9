// Tests of the `oracle` encoder: z is the normalized true context (the non-fixed features only),
// deterministic, loaded through the registry, with a state tag.
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "bcpo/config.hpp"
#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "oracle_encoder.hpp"

using Catch::Matchers::Contains;

namespace {

const bcpo::Registry& registry() {
  static const bcpo::Registry r({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return r;
}

bcpo::ContextFeature feature(std::string name, double low, double high) {
  return {.name = std::move(name),
          .unit = "",
          .description = "",
          .default_value = low,
          .valid = {0.01, 10.0},
          .train = {low, high},
          .ood = {low, high},
          .extreme = {low, high}};
}

// CartPole-like: pole_mass, pole_length, cart_mass.
bcpo::ContextSpace cartpole() {
  return bcpo::ContextSpace({feature("pole_mass", 0.05, 0.2), feature("pole_length", 0.25, 1.0),
                             feature("cart_mass", 0.5, 2.0)});
}

// Builds the oracle from a config whose `context.train` may fix features.
std::shared_ptr<bcpo::Encoder> make(const std::string& yaml, bcpo::ContextSpace* space_out) {
  bcpo::ConfigNode root = bcpo::parse_yaml(yaml, "oracle.yaml");
  bcpo::EncoderArgs args;
  args.observation_dim = 4;
  args.action_dim = 1;
  args.context_space = root.find("context") != nullptr
                           ? bcpo::configure_context_space(cartpole(), *root.find("context"))
                           : cartpole();
  if (space_out != nullptr)
    *space_out = args.context_space;
  return registry().make_encoder(*root.find("encoder"), args);
}

Eigen::MatrixXf normalized(const bcpo::ContextSpace& space,
                           const std::vector<bcpo::Context>& contexts) {
  Eigen::MatrixXf out(static_cast<Eigen::Index>(space.size()),
                      static_cast<Eigen::Index>(contexts.size()));
  for (std::size_t j = 0; j < contexts.size(); ++j) {
    const auto z = space.normalize(contexts[j]);
    for (std::size_t i = 0; i < z.size(); ++i)
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = static_cast<float>(z[i]);
  }
  return out;
}

}  // namespace

TEST_CASE("oracle: loads through the registry and reads the true context", "[oracle]") {
  bcpo::ContextSpace space;
  auto enc = make("encoder:\n  name: oracle\n", &space);
  CHECK(enc->latent_dim() == 3);
  CHECK(enc->window_length() == 0);
  CHECK_FALSE(enc->trainable());
  CHECK(enc->uses_true_context());
}

TEST_CASE("oracle: z equals the normalized context, deterministically", "[oracle]") {
  bcpo::ContextSpace space;
  auto enc = make("encoder:\n  name: oracle\n", &space);
  const std::vector<bcpo::Context> cs = {
      {{0.05, 0.25, 0.5}}, {{0.2, 1.0, 2.0}}, {{0.125, 0.625, 1.25}}, {{0.1, 0.4, 1.7}}};
  const Eigen::MatrixXf contexts = normalized(space, cs);
  Eigen::MatrixXf mean, log_std;
  enc->encode(bcpo::WindowBatch{}, contexts, mean, log_std);
  REQUIRE(mean.rows() == 3);
  REQUIRE(mean.cols() == 4);
  REQUIRE(log_std.rows() == 3);
  REQUIRE(log_std.cols() == 4);
  CHECK(mean.isApprox(contexts));
  CHECK(mean(0, 0) == Approx(-1.0f));
  CHECK(mean(1, 1) == Approx(1.0f));
  CHECK(mean(2, 2) == Approx(0.0f).margin(1e-6));
  CHECK((log_std.array() <= -10.0f).all());
}

TEST_CASE("oracle: a fixed feature is left out of z", "[oracle]") {
  bcpo::ContextSpace space;
  auto enc = make("context:\n  train:\n    pole_length: 0.5\nencoder:\n  name: oracle\n", &space);
  REQUIRE(space[1].train.width() == 0.0);
  CHECK(enc->latent_dim() == 2);
  const std::vector<bcpo::Context> cs = {{{0.05, 0.5, 2.0}}, {{0.2, 0.5, 0.5}}};
  const Eigen::MatrixXf contexts = normalized(space, cs);
  Eigen::MatrixXf mean, log_std;
  enc->encode(bcpo::WindowBatch{}, contexts, mean, log_std);
  REQUIRE(mean.rows() == 2);
  REQUIRE(mean.cols() == 2);
  CHECK(mean(0, 0) == Approx(-1.0f));
  CHECK(mean(1, 0) == Approx(1.0f));
  CHECK(mean(0, 1) == Approx(1.0f));
  CHECK(mean(1, 1) == Approx(-1.0f));
  CHECK(log_std.rows() == 2);

  // Every feature fixed: nothing to encode, z is empty like domain randomization.
  bcpo::plugins::OracleEncoder none(bcpo::ContextSpace({feature("kappa", 1.0, 1.0)}));
  CHECK(none.latent_dim() == 0);
  none.encode(bcpo::WindowBatch{}, Eigen::MatrixXf::Zero(1, 3), mean, log_std);
  CHECK(mean.rows() == 0);
  CHECK(mean.cols() == 3);
}

TEST_CASE("oracle: contexts of the wrong dimension are refused", "[oracle]") {
  auto enc = make("encoder:\n  name: oracle\n", nullptr);
  Eigen::MatrixXf mean, log_std;
  CHECK_THROWS_AS(enc->encode(bcpo::WindowBatch{}, Eigen::MatrixXf::Zero(2, 4), mean, log_std),
                  bcpo::ContextError);
}

TEST_CASE("oracle: update returns no metrics, state round-trips, foreign refused", "[oracle]") {
  auto enc = make("encoder:\n  name: oracle\n", nullptr);
  bcpo::Rng rng(1);
  CHECK(enc->update(bcpo::EncoderBatch{}, 0.1, rng).metrics.empty());
  std::stringstream saved;
  enc->save(saved);
  const std::string text = saved.str();
  CHECK_NOTHROW(enc->load(saved));
  std::stringstream foreign("bcpo-dr-encoder-v1\n");
  CHECK_THROWS_WITH(enc->load(foreign), Contains("not an oracle encoder"));
  // The same tag for another context layout (one feature fixed) is refused too.
  auto fixed = make("context:\n  train:\n    cart_mass: 1.0\nencoder:\n  name: oracle\n", nullptr);
  std::stringstream other(text);
  CHECK_THROWS_WITH(fixed->load(other), Contains("another context layout"));
}

TEST_CASE("oracle: has no config keys", "[oracle]") {
  CHECK_THROWS_WITH(make("encoder:\n  name: oracle\n  noise_std: 0.1\n", nullptr),
                    Contains("oracle.yaml:3") && Contains("encoder.noise_std"));
}
