// Tests of the `curriculum` context sampler: the range of its samples, the growth schedule of the
// bins, the return ordering, its density, its checkpointed state and its config errors.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "bcpo/config.hpp"
#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/testing.hpp"
#include "curriculum_sampler.hpp"

using bcpo::plugins::CurriculumSampler;
using Catch::Matchers::Contains;

namespace {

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

bcpo::ContextSpace kappa_space() {
  return bcpo::ContextSpace({feature("kappa", 0.75, 2.0)});
}

bcpo::ContextSpace cartpole() {
  return bcpo::ContextSpace({feature("pole_mass", 0.05, 0.2), feature("pole_length", 0.25, 1.0),
                             feature("cart_mass", 0.5, 2.0)});
}

const bcpo::Registry& registry() {
  static const bcpo::Registry r({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  return r;
}

std::shared_ptr<bcpo::ContextSampler> make(const std::string& extra,
                                           const bcpo::ContextSpace& env_space) {
  bcpo::ConfigNode root =
      bcpo::parse_yaml("context:\n  sampler: curriculum\n" + extra, "sampler.yaml");
  bcpo::ConfigNode& context = *root.find("context");
  bcpo::SamplerArgs args{bcpo::configure_context_space(env_space, context)};
  return registry().make_context_sampler(context, args);
}

CurriculumSampler& as_curriculum(const std::shared_ptr<bcpo::ContextSampler>& s) {
  auto* c = dynamic_cast<CurriculumSampler*>(s.get());
  REQUIRE(c != nullptr);
  return *c;
}

CurriculumSampler direct(const bcpo::ContextSpace& space, int initial, int final_bins, int every,
                         double temperature = 1.0) {
  return CurriculumSampler(space, {initial, final_bins, every, temperature});
}

}  // namespace

TEST_CASE("curriculum: samples lie inside the train range, fixed features at their value",
          "[curriculum]") {
  auto sampler = make("  train:\n    pole_length: 0.5\n", cartpole());
  bcpo::Rng rng(5);
  for (int i = 0; i < 3000; ++i) {
    const bcpo::Context c = sampler->sample(rng);
    REQUIRE(c.values.size() == 3);
    REQUIRE(c.values[0] >= 0.05);
    REQUIRE(c.values[0] <= 0.2);
    REQUIRE(c.values[1] == 0.5);
    REQUIRE(c.values[2] >= 0.5);
    REQUIRE(c.values[2] <= 2.0);
    sampler->observe(c, 100.0 * c.values[0] - c.values[2]);
  }
}

TEST_CASE("curriculum: the bin count grows on schedule", "[curriculum]") {
  auto sampler = make("  bins_initial: 2\n  bins_final: 4\n  grow_every: 10\n",
                      bcpo::ContextSpace({feature("a", 0.1, 1.0), feature("b", 1.0, 3.0)}));
  CurriculumSampler& c = as_curriculum(sampler);
  bcpo::Rng rng(2);
  CHECK(c.bins() == 2);
  CHECK(c.num_cells() == 4);
  const std::vector<std::pair<int, int>> expected = {{9, 2}, {10, 3}, {19, 3}, {20, 4}, {45, 4}};
  int done = 0;
  for (const auto& [episodes, bins] : expected) {
    for (; done < episodes; ++done)
      sampler->observe(sampler->sample(rng), rng.uniform());
    INFO("after " << episodes << " episodes");
    CHECK(c.episodes() == episodes);
    CHECK(c.bins() == bins);
    CHECK(c.num_cells() == static_cast<std::size_t>(bins * bins));
  }
  // The defaults: 2 bins growing to 8, one more every 50 episodes.
  auto defaults = make("", kappa_space());
  CurriculumSampler& d = as_curriculum(defaults);
  CHECK(d.bins() == 2);
  for (int i = 0; i < 49; ++i)
    d.observe({{1.0}}, 1.0);
  CHECK(d.bins() == 2);
  d.observe({{1.0}}, 1.0);
  CHECK(d.bins() == 3);
  for (int i = 0; i < 1000; ++i)
    d.observe({{1.0}}, 1.0);
  CHECK(d.bins() == 8);
}

TEST_CASE("curriculum: bins with a higher average return are sampled more often", "[curriculum]") {
  auto sampler = make("  bins_initial: 4\n  bins_final: 4\n  temperature: 0.5\n", kappa_space());
  CurriculumSampler& c = as_curriculum(sampler);
  // Light kappa (bin 0) is easy: high return; heavy kappa (bin 3) is hard.
  bcpo::Rng rng(11);
  for (int i = 0; i < 400; ++i) {
    const bcpo::Context ctx = sampler->sample(rng);
    sampler->observe(ctx, 1000.0 - 400.0 * ctx.values[0] + rng.normal(0.0, 10.0));
  }
  std::vector<int> counts(4, 0);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto cell = c.cell_of(sampler->sample(rng));
    REQUIRE(cell.has_value());
    ++counts[*cell];
  }
  INFO("counts " << counts[0] << " " << counts[1] << " " << counts[2] << " " << counts[3]);
  CHECK(counts[0] > counts[1]);
  CHECK(counts[1] > counts[2]);
  CHECK(counts[2] > counts[3]);
  CHECK(counts[0] > 4 * counts[3]);  // softmax over a spread of 1 at temperature 0.5: ~e^2
  const auto& p = c.cell_probabilities();
  CHECK(counts[0] / double(n) == Approx(p[0]).margin(0.015));
  CHECK(counts[3] / double(n) == Approx(p[3]).margin(0.015));
}

TEST_CASE("curriculum: unvisited bins get the highest priority, no data means uniform",
          "[curriculum]") {
  CurriculumSampler c = direct(kappa_space(), 4, 4, 1000);
  for (double p : c.cell_probabilities())
    CHECK(p == Approx(0.25));
  c.observe(c.cell_center(0), 0.0);
  for (double p : c.cell_probabilities())
    CHECK(p == Approx(0.25));  // one value: no spread yet
  c.observe(c.cell_center(1), 10.0);
  const auto& p = c.cell_probabilities();
  CHECK(p[1] == Approx(p[2]));
  CHECK(p[2] == Approx(p[3]));
  CHECK(p[0] < p[1]);
  CHECK(p[1] / p[0] == Approx(std::exp(1.0)));
}

TEST_CASE("curriculum: the density integrates to 1 and is 0 outside the train range",
          "[curriculum]") {
  const bcpo::ContextSpace space(
      {feature("a", 0.5, 2.0), feature("fixed", 1.0, 1.0), feature("b", 0.25, 1.0)});
  CurriculumSampler c = direct(space, 3, 5, 7, 0.7);
  bcpo::Rng rng(4);
  for (int i = 0; i < 30; ++i) {
    const bcpo::Context ctx = c.sample(rng);
    c.observe(ctx, std::sin(5 * ctx.values[0]) + ctx.values[2]);
  }
  REQUIRE(c.bins() == 5);  // 3 + 30 / 7 = 7, capped at bins_final
  // Exactly, over the cells: density at each center times the cell's volume.
  const double volume = (1.5 / 5) * (0.75 / 5);
  double total = 0.0;
  for (std::size_t cell = 0; cell < c.num_cells(); ++cell)
    total += c.probability(c.cell_center(cell)) * volume;
  CHECK(total == Approx(1.0).epsilon(1e-12));
  // Numerically, by a midpoint rule on a grid that does not align with the bins.
  const int m = 301;
  double riemann = 0.0;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) {
      const double a = 0.5 + (i + 0.5) * 1.5 / m, b = 0.25 + (j + 0.5) * 0.75 / m;
      riemann += c.probability({{a, 1.0, b}});
    }
  }
  CHECK(riemann * (1.5 / m) * (0.75 / m) == Approx(1.0).margin(0.02));
  // Not uniform any more, but positive everywhere inside.
  CHECK(c.probability({{0.5, 1.0, 0.25}}) > 0.0);
  CHECK(c.probability({{2.0, 1.0, 1.0}}) > 0.0);
  CHECK(c.probability({{2.01, 1.0, 0.5}}) == 0.0);
  CHECK(c.probability({{0.49, 1.0, 0.5}}) == 0.0);
  CHECK(c.probability({{1.0, 1.0, 1.2}}) == 0.0);
  CHECK(c.probability({{1.0, 1.1, 0.5}}) == 0.0);  // the fixed feature at another value
  CHECK_THROWS_AS(c.probability({{1.0, 0.5}}), bcpo::ContextError);
}

TEST_CASE("curriculum: before any return the density is the uniform one", "[curriculum]") {
  auto sampler = make("", cartpole());
  CHECK(sampler->probability({{0.1, 0.5, 1.0}}) == Approx(1.0 / (0.15 * 0.75 * 1.5)));
}

TEST_CASE("curriculum: the state round-trips and gives the same next samples", "[curriculum]") {
  const std::string cfg = "  bins_initial: 2\n  bins_final: 6\n  grow_every: 8\n";
  auto a = make(cfg, cartpole());
  bcpo::Rng rng(9);
  for (int i = 0; i < 37; ++i) {
    const bcpo::Context ctx = a->sample(rng);
    a->observe(ctx, 10.0 * ctx.values[0] - ctx.values[1] + rng.normal());
  }
  std::stringstream saved;
  a->save(saved);
  auto b = make(cfg, cartpole());
  b->load(saved);
  CHECK(as_curriculum(b).bins() == as_curriculum(a).bins());
  CHECK(as_curriculum(b).episodes() == 37);
  CHECK(as_curriculum(b).cell_probabilities() == as_curriculum(a).cell_probabilities());
  bcpo::Rng ra(123), rb(123);
  for (int i = 0; i < 200; ++i) {
    const bcpo::Context x = a->sample(ra);
    const bcpo::Context y = b->sample(rb);
    REQUIRE(x == y);
    REQUIRE(a->probability(x) == b->probability(y));
    a->observe(x, x.values[2]);
    b->observe(y, y.values[2]);
  }
  // Saving again gives the same text.
  std::stringstream sa, sb;
  a->save(sa);
  b->save(sb);
  CHECK(sa.str() == sb.str());
}

TEST_CASE("curriculum: foreign or mismatched state is refused", "[curriculum]") {
  auto sampler = make("", cartpole());
  std::stringstream uniform("bcpo-uniform-sampler-v1\n");
  CHECK_THROWS_WITH(sampler->load(uniform), Contains("not a curriculum sampler"));
  std::stringstream other_space;
  make("", kappa_space())->save(other_space);
  CHECK_THROWS_WITH(sampler->load(other_space), Contains("1 varying context features"));
  std::stringstream too_many;
  auto big = make("  bins_initial: 9\n  bins_final: 9\n", cartpole());
  big->save(too_many);
  CHECK_THROWS_WITH(sampler->load(too_many), Contains("9 bins per feature"));
  std::stringstream good;
  sampler->save(good);
  std::string text = good.str();
  std::stringstream truncated(text.substr(0, text.size() / 2));
  CHECK_THROWS_WITH(sampler->load(truncated), Contains("cannot load"));
  // A failed load leaves the sampler usable.
  bcpo::Rng rng(1);
  CHECK(sampler->probability(sampler->sample(rng)) > 0.0);
}

TEST_CASE("curriculum: config errors name the key with file and line", "[curriculum]") {
  CHECK_THROWS_WITH(
      make("  bins_initial: 4\n  bins_final: 2\n", kappa_space()),
      Contains("sampler.yaml:4") && Contains("context.bins_final") && Contains(">= bins_initial"));
  CHECK_THROWS_AS(make("  bins_initial: 4\n  bins_final: 2\n", kappa_space()), bcpo::ConfigError);
  CHECK_THROWS_WITH(make("  bins_initial: 0\n", kappa_space()),
                    Contains("sampler.yaml:3") && Contains("context.bins_initial"));
  CHECK_THROWS_WITH(make("  grow_every: 0\n", kappa_space()),
                    Contains("sampler.yaml:3") && Contains("context.grow_every"));
  CHECK_THROWS_WITH(make("  temperature: 0\n", kappa_space()),
                    Contains("sampler.yaml:3") && Contains("context.temperature"));
  CHECK_THROWS_WITH(make("  temperature: 1.0\n  bins: 3\n", kappa_space()),
                    Contains("sampler.yaml:4") && Contains("context.bins"));
  CHECK_THROWS_WITH(make("  bins_final: 2000\n", cartpole()), Contains("sampler.yaml:3") &&
                                                                  Contains("context.bins_final") &&
                                                                  Contains("grid cells"));
}

TEST_CASE("curriculum: the SDK's round-trip check finds no difference", "[curriculum]") {
  const std::string cfg = "  bins_initial: 2\n  bins_final: 6\n  grow_every: 8\n";
  auto used = make(cfg, cartpole());
  bcpo::Rng rng(9);
  for (int i = 0; i < 37; ++i) {
    const bcpo::Context ctx = used->sample(rng);
    used->observe(ctx, 10.0 * ctx.values[0] - ctx.values[1]);
  }
  auto fresh = make(cfg, cartpole());
  bcpo::Rng probe(4);
  std::vector<bcpo::Context> probes;
  for (int i = 0; i < 8; ++i)
    probes.push_back(used->sample(probe));
  const auto problems = bcpo::testing::sampler_round_trip_problems(*used, *fresh, probes);
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}
