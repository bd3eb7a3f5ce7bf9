#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include <sstream>

#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/testing.hpp"

namespace {
bcpo::SamplerArgs kappa_args() {
  return {bcpo::ContextSpace({{.name = "kappa",
                               .unit = "",
                               .description = "",
                               .default_value = 1.0,
                               .valid = {0.0, 10},
                               .train = {0.0, 2.0},
                               .ood = {0.0, 2.5},
                               .extreme = {0.01, 5}}})};
}
}  // namespace

TEST_CASE("stratified visits every cell once per cycle") {
  const bcpo::Registry registry({{PLUGIN_DIR, "example build"}});
  bcpo::ConfigNode root = bcpo::parse_yaml("context: {sampler: stratified, strata: 4}", "t.yaml");
  auto sampler = registry.make_context_sampler(*root.find("context"), kappa_args());
  bcpo::Rng rng(3);
  std::vector<int> visits(4, 0);
  for (int i = 0; i < 8; ++i)
    visits.at(static_cast<int>(sampler->sample(rng).values[0] / 0.5))++;
  CHECK(visits == std::vector<int>{2, 2, 2, 2});
  CHECK(sampler->probability({{1.0}}) == Approx(0.5));
}

TEST_CASE("stratified checks its own key and restores its position") {
  const bcpo::Registry registry({{PLUGIN_DIR, "example build"}});
  bcpo::ConfigNode bad = bcpo::parse_yaml("context: {sampler: stratified, strata: 0}", "t.yaml");
  CHECK_THROWS_AS(registry.make_context_sampler(*bad.find("context"), kappa_args()),
                  bcpo::ConfigError);
  bcpo::ConfigNode root = bcpo::parse_yaml("context: {sampler: stratified, strata: 2}", "t.yaml");
  auto a = registry.make_context_sampler(*root.find("context"), kappa_args());
  bcpo::Rng rng(1);
  a->sample(rng);
  std::stringstream state;
  a->save(state);
  auto b = registry.make_context_sampler(*root.find("context"), kappa_args());
  b->load(state);
  bcpo::Rng r1(5), r2(5);
  CHECK(a->sample(r1) == b->sample(r2));
}

TEST_CASE("stratified passes the SDK's save/load check") {
  // Loads the used sampler's bytes into a fresh one and drives both alike (bcpo/testing.hpp).
  const bcpo::Registry registry({{PLUGIN_DIR, "example build"}});
  bcpo::ConfigNode root = bcpo::parse_yaml("context: {sampler: stratified, strata: 3}", "t.yaml");
  auto used = registry.make_context_sampler(*root.find("context"), kappa_args());
  bcpo::Rng rng(2);
  for (int i = 0; i < 4; ++i)
    used->sample(rng);
  auto fresh = registry.make_context_sampler(*root.find("context"), kappa_args());
  const auto problems =
      bcpo::testing::sampler_round_trip_problems(*used, *fresh, {{{0.3}}, {{1.9}}});
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}
