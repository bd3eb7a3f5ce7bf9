#include <catch2/catch.hpp>

#include <sstream>

#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"

using Catch::Matchers::Contains;

namespace {

bcpo::ContextSpace two_features() {
  return bcpo::ContextSpace({
      {.name = "mass",
       .unit = "kg",
       .description = "",
       .default_value = 1.0,
       .valid = {0.1, 10.0},
       .train = {0.75, 2.0},
       .ood = {0.5, 2.5},
       .extreme = {0.1, 5.0}},
      {.name = "length",
       .unit = "m",
       .description = "",
       .default_value = 0.5,
       .valid = {0.05, 5.0},
       .train = {0.25, 1.0},
       .ood = {0.2, 1.5},
       .extreme = {0.05, 2.5}},
  });
}

const bcpo::Registry& registry() {
  static const bcpo::Registry r({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return r;
}

std::shared_ptr<bcpo::ContextSampler> make(const std::string& yaml,
                                           const bcpo::ContextSpace& env_space) {
  bcpo::ConfigNode root = bcpo::parse_yaml(yaml, "sampler.yaml");
  bcpo::ConfigNode& context = *root.find("context");
  bcpo::SamplerArgs args{bcpo::configure_context_space(env_space, context)};
  return registry().make_context_sampler(context, args);
}

}  // namespace

TEST_CASE("uniform sampler draws every feature uniformly inside its train range") {
  auto sampler = make("context:\n  sampler: uniform\n", two_features());
  bcpo::Rng rng(7);
  const int n = 20000;
  double sum_mass = 0, sum_sq_mass = 0, sum_length = 0;
  for (int i = 0; i < n; ++i) {
    const bcpo::Context c = sampler->sample(rng);
    REQUIRE(c.values.size() == 2);
    REQUIRE(c.values[0] >= 0.75);
    REQUIRE(c.values[0] < 2.0);
    REQUIRE(c.values[1] >= 0.25);
    REQUIRE(c.values[1] < 1.0);
    sum_mass += c.values[0];
    sum_sq_mass += c.values[0] * c.values[0];
    sum_length += c.values[1];
  }
  const double mean_mass = sum_mass / n;
  const double var_mass = sum_sq_mass / n - mean_mass * mean_mass;
  CHECK(mean_mass == Approx(1.375).margin(0.01));
  CHECK(var_mass == Approx(1.25 * 1.25 / 12.0).epsilon(0.03));
  CHECK(sum_length / n == Approx(0.625).margin(0.01));
}

TEST_CASE("uniform sampler reports the density and zero outside the range") {
  auto sampler = make("context:\n  sampler: uniform\n", two_features());
  CHECK(sampler->probability({{1.0, 0.5}}) == Approx(1.0 / (1.25 * 0.75)));
  CHECK(sampler->probability({{2.1, 0.5}}) == 0.0);
  CHECK(sampler->probability({{1.0, 0.2}}) == 0.0);
  CHECK_THROWS_AS(sampler->probability({{1.0}}), bcpo::ContextError);
}

TEST_CASE("uniform sampler uses the config's ranges and fixes single values") {
  auto sampler =
      make("context:\n  sampler: uniform\n  train:\n    mass: [1.0, 1.5]\n    length: 0.6\n",
           two_features());
  bcpo::Rng rng(1);
  for (int i = 0; i < 1000; ++i) {
    const bcpo::Context c = sampler->sample(rng);
    REQUIRE(c.values[0] >= 1.0);
    REQUIRE(c.values[0] < 1.5);
    REQUIRE(c.values[1] == 0.6);
  }
  // The fixed feature contributes a factor 1.
  CHECK(sampler->probability({{1.2, 0.6}}) == Approx(2.0));
}

TEST_CASE("uniform sampler is reproducible from the seed") {
  auto sampler = make("context:\n  sampler: uniform\n", two_features());
  bcpo::Rng a(42), b(42), c(43);
  const auto x = sampler->sample(a);
  CHECK(x == sampler->sample(b));
  CHECK_FALSE(x == sampler->sample(c));
}

TEST_CASE("a train range outside the validity bounds is a config error with file and line") {
  const std::string yaml = "context:\n  sampler: uniform\n  train:\n    mass: [0.05, 2.0]\n";
  try {
    make(yaml, two_features());
    FAIL("expected a ConfigError");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("sampler.yaml:4"));
    CHECK_THAT(e.what(), Contains("context.train.mass"));
    CHECK_THAT(e.what(), Contains("validity bounds [0.1, 10]"));
  }
}

TEST_CASE("an unknown context feature is a config error suggesting the closest") {
  const std::string yaml = "context:\n  sampler: uniform\n  train:\n    lenght: [0.3, 0.4]\n";
  try {
    make(yaml, two_features());
    FAIL("expected a ConfigError");
  } catch (const bcpo::ConfigError& e) {
    CHECK_THAT(e.what(), Contains("sampler.yaml:4:5"));
    CHECK_THAT(e.what(), Contains("did you mean 'length'"));
  }
}

TEST_CASE("a reversed range and an unknown sampler key are config errors") {
  CHECK_THROWS_WITH(
      make("context:\n  sampler: uniform\n  train:\n    mass: [2.0, 1.0]\n", two_features()),
      Contains("sampler.yaml:4") && Contains("above high"));
  CHECK_THROWS_WITH(make("context:\n  sampler: uniform\n  bins: 3\n", two_features()),
                    Contains("sampler.yaml:3:3") && Contains("unknown key 'context.bins'"));
}

TEST_CASE("uniform sampler state round-trips and refuses foreign state") {
  auto sampler = make("context:\n  sampler: uniform\n", two_features());
  std::stringstream saved;
  sampler->save(saved);
  CHECK_NOTHROW(sampler->load(saved));
  std::stringstream foreign("curriculum-v1\n");
  CHECK_THROWS_WITH(sampler->load(foreign), Contains("not a uniform sampler"));
}
