#include <catch2/catch.hpp>

#include "bcpo/context.hpp"
#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"

using Catch::Matchers::Contains;

namespace {
bcpo::ContextSpace kappa_space() {
  return bcpo::ContextSpace({{.name = "kappa",
                              .unit = "",
                              .description = "global mass scale",
                              .default_value = 1.0,
                              .valid = {0.01, 10.0},
                              .train = {0.75, 2.0},
                              .ood = {0.5, 2.5},
                              .extreme = {0.1, 5.0}}});
}
}  // namespace

TEST_CASE("contexts outside the validity bounds are refused with the feature name") {
  const auto space = kappa_space();
  CHECK_NOTHROW(space.validate({{2.0}}));
  CHECK_THROWS_WITH(space.validate({{0.0}}), Contains("'kappa' = 0") && Contains("[0.01, 10]"));
  CHECK_THROWS_WITH(space.validate({{-1.0}}), Contains("kappa"));
  CHECK_THROWS_WITH(space.validate({{std::nan("")}}), Contains("kappa"));
  CHECK_THROWS_WITH(space.validate({{1.0, 2.0}}), Contains("2 values"));
  CHECK_THROWS_AS(space.make({{"kapa", 1.0}}), bcpo::ContextError);
  CHECK_THROWS_WITH(space.make({{"kapa", 1.0}}), Contains("known features: kappa"));
}

TEST_CASE("normalize maps the train range onto [-1, 1]") {
  const auto space = kappa_space();
  CHECK(space.normalize({{0.75}})[0] == Approx(-1.0));
  CHECK(space.normalize({{2.0}})[0] == Approx(1.0));
  CHECK(space.normalize({{1.375}})[0] == Approx(0.0));
  CHECK(space.format({{1.5}}) == "kappa=1.5");
}

TEST_CASE("the context section narrows train and eval ranges inside the validity bounds") {
  const auto root = bcpo::parse_yaml(
      "context:\n  train: {kappa: [1.0, 1.5]}\n  eval: {kappa: [0.2, 3.0]}\n", "ctx.yaml");
  const auto space = bcpo::configure_context_space(kappa_space(), *root.find("context"));
  CHECK(space[0].train == bcpo::Range{1.0, 1.5});
  CHECK(space[0].ood == bcpo::Range{0.2, 3.0});
  const auto bad = bcpo::parse_yaml("context:\n  train: {kappa: [0.0, 1.5]}\n", "ctx.yaml");
  CHECK_THROWS_WITH(bcpo::configure_context_space(kappa_space(), *bad.find("context")),
                    Contains("ctx.yaml:2") && Contains("validity bounds"));
  const auto malformed = bcpo::parse_yaml("context:\n  train: {kappa: [1, 2, 3]}\n", "ctx.yaml");
  CHECK_THROWS_WITH(bcpo::configure_context_space(kappa_space(), *malformed.find("context")),
                    Contains("[low, high]"));
}
