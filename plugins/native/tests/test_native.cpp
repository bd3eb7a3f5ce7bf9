// Tests of the native backend: the equations against hand-computed values (a plain-Python
// re-implementation of Gymnasium's formulas), the Env contract, and loading through the registry.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <numbers>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "message_of.hpp"

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "native_tasks.hpp"

// Every operator new counted, so a test can check that step() does not allocate.
#include "counting_new.hpp"

namespace {

using bcpo::native::CartPole;
using bcpo::native::Pendulum;

using bcpo::test::message_of;

struct Trajectory {
  std::vector<std::vector<float>> observations;
  std::vector<double> rewards;
  bool operator==(const Trajectory&) const = default;
};

std::vector<float> to_vector(const Eigen::VectorXf& v) {
  return {v.data(), v.data() + v.size()};
}

// Reset, then a fixed, varied action sequence (scaled to the action bound) until done or `steps`.
Trajectory rollout(bcpo::Env& env, int steps) {
  Trajectory t;
  Eigen::VectorXf obs;
  env.reset(obs);
  t.observations.push_back(to_vector(obs));
  const float bound = env.info().action_space.high[0];
  bcpo::StepResult r;
  for (int i = 0; i < steps; ++i) {
    const float a = bound * static_cast<float>(std::sin(0.7 * i));
    env.step(std::span<const float>(&a, 1), r);
    t.observations.push_back(to_vector(r.observation));
    t.rewards.push_back(r.reward);
    if (r.done())
      break;
  }
  return t;
}

void step_with(bcpo::Env& env, float a, bcpo::StepResult& r) {
  env.step(std::span<const float>(&a, 1), r);
}

bcpo::Context with(const bcpo::Env& env, const std::string& feature, double value) {
  bcpo::Context c = env.info().context_space.defaults();
  c.values[env.info().context_space.index_of(feature)] = value;
  return c;
}

}  // namespace

TEST_CASE("native: spaces and info", "[native]") {
  CartPole cartpole;
  Pendulum pendulum;
  const auto& c = cartpole.info();
  const auto& p = pendulum.info();
  CHECK(c.backend == "native");
  CHECK(c.task == "cartpole");
  CHECK(c.observation_space.dim() == 4);
  CHECK(c.action_space.dim() == 1);
  CHECK(c.action_space.low[0] == -1.0f);
  CHECK(c.action_space.high[0] == 1.0f);
  CHECK(c.dt == 0.02);
  CHECK(c.frame_skip == 1);
  CHECK(c.max_steps == 500);
  CHECK(p.task == "pendulum");
  CHECK(p.observation_space.dim() == 3);
  CHECK(p.action_space.dim() == 1);
  CHECK(p.action_space.low[0] == -2.0f);
  CHECK(p.action_space.high[0] == 2.0f);
  CHECK(p.dt == 0.05);
  CHECK(p.max_steps == 200);
  CHECK_NOTHROW(c.observation_space.check("cartpole observations"));
  CHECK_NOTHROW(p.observation_space.check("pendulum observations"));

  Eigen::VectorXf obs;
  cartpole.reset(obs);
  CHECK(obs.size() == 4);
  pendulum.reset(obs);
  REQUIRE(obs.size() == 3);
  CHECK(p.observation_space.contains(std::span<const float>(obs.data(), 3)));
  CHECK(Pendulum(7).info().max_steps == 7);
  CHECK_THROWS_AS(CartPole(0), bcpo::Error);
}

TEST_CASE("native: context features and their ranges", "[native]") {
  const auto names = [](const bcpo::ContextSpace& s) {
    std::vector<std::string> out;
    for (const auto& f : s.features())
      out.push_back(f.name);
    return out;
  };
  const auto cs = CartPole::make_context_space();
  const auto ps = Pendulum::make_context_space();
  CHECK(names(cs) == std::vector<std::string>{"pole_mass", "pole_length", "cart_mass"});
  CHECK(names(ps) == std::vector<std::string>{"m", "l", "g"});
  CHECK(cs.defaults().values == std::vector<double>{0.1, 0.5, 1.0});
  CHECK(ps.defaults().values == std::vector<double>{1.0, 1.0, 10.0});
  // Every range nests inside the validity bounds and holds the default.
  for (const auto* space : {&cs, &ps}) {
    for (const auto& f : space->features()) {
      INFO(f.name);
      CHECK(f.train.contains(f.default_value));
      CHECK(f.train.inside(f.ood));
      CHECK(f.extreme.inside(f.valid));
      CHECK(f.ood.inside(f.extreme));
    }
  }
  const auto& pl = cs[CartPole::kPoleLength];
  CHECK(pl.train == bcpo::Range{0.375, 1.0});
  CHECK(pl.ood == bcpo::Range{0.25, 1.25});
  CHECK(pl.extreme == bcpo::Range{0.05, 2.5});
  CHECK(pl.valid == bcpo::Range{0.025, 5.0});
  CHECK(ps[Pendulum::kGravity].train == bcpo::Range{7.5, 20.0});
  CHECK(ps[Pendulum::kMass].valid == bcpo::Range{0.05, 20.0});
}

TEST_CASE("native: one cartpole Euler step matches the hand-computed one", "[native]") {
  CartPole env;
  Eigen::VectorXf obs;
  bcpo::StepResult r;

  SECTION("default context") {
    env.reset(obs);
    env.set_state({0.1, -0.2, 0.05, 0.3});
    step_with(env, 0.5f, r);
    const auto& s = env.state();
    CHECK(s.x == Approx(0.096).margin(1e-12));
    CHECK(s.x_dot == Approx(-0.1031682129973254).margin(1e-12));
    CHECK(s.theta == Approx(0.056).margin(1e-12));
    CHECK(s.theta_dot == Approx(0.16962771704043264).margin(1e-12));
    CHECK(r.reward == 1.0);
    CHECK_FALSE(r.done());
    REQUIRE(r.observation.size() == 4);
    CHECK(r.observation[1] == static_cast<float>(s.x_dot));
    CHECK(r.observation[3] == static_cast<float>(s.theta_dot));
  }
  SECTION("another context, applied at reset") {
    env.set_context(env.info().context_space.make(
        {{"pole_mass", 0.2}, {"pole_length", 0.8}, {"cart_mass", 1.5}}));
    env.reset(obs);
    env.set_state({0.1, -0.2, 0.05, 0.3});
    step_with(env, 0.5f, r);
    CHECK(env.state().x_dot == Approx(-0.1364367571504088).margin(1e-12));
    CHECK(env.state().theta_dot == Approx(0.24966760484013303).margin(1e-12));
  }
  SECTION("actions are clipped to [-1, 1]") {
    env.reset(obs);
    env.set_state({0.0, 0.0, 0.0, 0.0});
    step_with(env, 7.0f, r);
    const CartPole::State clipped = env.state();
    env.reset(obs);
    env.set_state({0.0, 0.0, 0.0, 0.0});
    step_with(env, 1.0f, r);
    CHECK(env.state().x_dot == clipped.x_dot);
    // From rest: sin(theta) = 0, cos(theta) = 1.
    const double temp = 10.0 / 1.1;
    const double thetaacc = -temp / (0.5 * (4.0 / 3.0 - 0.1 / 1.1));
    CHECK(env.state().x_dot == Approx(0.02 * (temp - 0.05 * thetaacc / 1.1)).margin(1e-12));
    CHECK(env.state().theta_dot == Approx(0.02 * thetaacc).margin(1e-12));
    CHECK(env.state().x_dot > 0.0);
  }
}

TEST_CASE("native: pendulum reward and update follow Pendulum-v1", "[native]") {
  Pendulum env;
  Eigen::VectorXf obs;
  bcpo::StepResult r;
  env.reset(obs);

  SECTION("angle_normalize is Python's floored modulo") {
    CHECK(Pendulum::angle_normalize(4.0) == Approx(-2.2831853071795862).margin(1e-15));
    CHECK(Pendulum::angle_normalize(-7.0) == Approx(-0.7168146928204138).margin(1e-15));
    CHECK(Pendulum::angle_normalize(std::numbers::pi) == Approx(-std::numbers::pi));
    CHECK(Pendulum::angle_normalize(-std::numbers::pi) == Approx(-std::numbers::pi));
  }
  SECTION("reward from the state before the update, torque clipped to 2") {
    env.set_state({4.0, -3.0});
    step_with(env, 3.0f, r);
    const double an = 4.0 - 2.0 * std::numbers::pi;
    CHECK(r.reward == Approx(-(an * an + 0.1 * 9.0 + 0.001 * 4.0)).margin(1e-12));
    CHECK(r.reward == Approx(-6.116935146920741).margin(1e-12));
    CHECK(env.state().theta == Approx(3.8366199064259527).margin(1e-12));
    CHECK(env.state().theta_dot == Approx(-3.267601871480946).margin(1e-12));
    CHECK(r.observation[0] == static_cast<float>(std::cos(env.state().theta)));
    CHECK(r.observation[1] == static_cast<float>(std::sin(env.state().theta)));
    CHECK(r.observation[2] == static_cast<float>(env.state().theta_dot));
  }
  SECTION("speed is clipped to 8") {
    env.set_state({1.0, 7.9});
    step_with(env, 2.0f, r);
    CHECK(r.reward == Approx(-7.245).margin(1e-12));
    CHECK(env.state().theta_dot == 8.0);
    CHECK(env.state().theta == Approx(1.4).margin(1e-12));
  }
  SECTION("m, l and g enter the update") {
    env.set_context(env.info().context_space.make({{"m", 1.5}, {"l", 0.8}, {"g", 12.0}}));
    env.reset(obs);
    env.set_state({-7.0, 1.5});
    step_with(env, -0.5f, r);
    CHECK(r.reward == Approx(-0.7390733038432241).margin(1e-12));
    CHECK(env.state().theta == Approx(-6.965861746177932).margin(1e-12));
    CHECK(env.state().theta_dot == Approx(0.6827650764413624).margin(1e-12));
  }
}

TEST_CASE("native: every context feature changes the dynamics", "[native]") {
  const auto check_all = [](bcpo::native::NativeEnv& base, bcpo::native::NativeEnv& varied) {
    for (const auto& f : base.info().context_space.features()) {
      INFO("feature " << f.name);
      base.seed(3);
      varied.seed(3);
      varied.set_context(with(varied, f.name, f.train.high));
      const Trajectory a = rollout(base, 40);
      const Trajectory b = rollout(varied, 40);
      CHECK(a.observations.front() == b.observations.front());  // same reset
      CHECK_FALSE(a == b);
    }
  };
  SECTION("cartpole") {
    CartPole base, varied;
    check_all(base, varied);
  }
  SECTION("pendulum") {
    Pendulum base, varied;
    check_all(base, varied);
  }
}

TEST_CASE("native: a context takes effect at the next reset", "[native]") {
  Pendulum a, b;
  a.seed(11);
  b.seed(11);
  Eigen::VectorXf oa, ob;
  a.reset(oa);
  b.reset(ob);
  bcpo::StepResult ra, rb;
  const bcpo::Context heavy = with(b, "m", 3.0);
  b.set_context(heavy);
  CHECK(b.context() == a.context());  // the running episode keeps its physics
  CHECK(b.total_mass() == 1.0);
  for (int i = 0; i < 20; ++i) {
    step_with(a, 1.5f, ra);
    step_with(b, 1.5f, rb);
    REQUIRE(to_vector(ra.observation) == to_vector(rb.observation));
  }
  a.reset(oa);
  b.reset(ob);
  CHECK(b.context() == heavy);
  CHECK(b.total_mass() == 3.0);
  step_with(a, 1.5f, ra);
  step_with(b, 1.5f, rb);
  CHECK(to_vector(ra.observation) != to_vector(rb.observation));
}

TEST_CASE("native: total_mass follows the context", "[native]") {
  CartPole cartpole;
  CHECK(cartpole.total_mass() == Approx(1.1));
  cartpole.set_context(cartpole.info().context_space.make({{"pole_mass", 0.2}, {"cart_mass", 2}}));
  CHECK(cartpole.total_mass() == Approx(2.2));
  Pendulum pendulum;
  pendulum.set_context(with(pendulum, "m", 0.6));
  CHECK(pendulum.total_mass() == 0.6);
}

TEST_CASE("native: bad contexts are ContextErrors naming the feature", "[native]") {
  CartPole cartpole;
  Pendulum pendulum;
  for (bcpo::native::NativeEnv* env : {static_cast<bcpo::native::NativeEnv*>(&cartpole),
                                       static_cast<bcpo::native::NativeEnv*>(&pendulum)}) {
    const bcpo::Context before = env->context();
    for (const auto& f : env->info().context_space.features()) {
      INFO(f.name);
      const auto too_high = message_of<bcpo::ContextError>(
          [&] { env->set_context(with(*env, f.name, f.valid.high * 1.5)); });
      CHECK_THAT(too_high, Catch::Contains("'" + f.name + "'"));
      const auto too_low = message_of<bcpo::ContextError>(
          [&] { env->set_context(with(*env, f.name, f.valid.low * 0.5)); });
      CHECK_THAT(too_low, Catch::Contains("'" + f.name + "'"));
      CHECK_THROWS_AS(env->set_context(with(*env, f.name, std::nan(""))), bcpo::ContextError);
    }
    CHECK(env->context() == before);  // a refused context changes nothing
    CHECK_THROWS_AS(env->set_context(bcpo::Context{{1.0}}), bcpo::ContextError);
  }
  const auto unknown = message_of<bcpo::ContextError>([&] {
    (void)cartpole.info().context_space.make({{"pole_mas", 0.2}});
  });
  CHECK_THAT(unknown, Catch::Contains("pole_mas") && Catch::Contains("pole_mass"));
  CHECK_THAT(message_of<bcpo::ContextError>([&] { (void)with(pendulum, "mass", 1.0); }),
             Catch::Contains("'mass'"));
}

TEST_CASE("native: seeding makes runs reproducible", "[native]") {
  const auto resets = [](bcpo::Env& env, std::uint64_t seed) {
    env.seed(seed);
    std::vector<Trajectory> out;
    for (int i = 0; i < 3; ++i)
      out.push_back(rollout(env, 30));
    return out;
  };
  SECTION("cartpole") {
    CartPole a, b;
    const auto first = resets(a, 42);
    CHECK(resets(b, 42) == first);
    CHECK(resets(a, 42) == first);  // reseeding restarts the stream
    const auto other = resets(b, 43);
    CHECK(other[0].observations.front() != first[0].observations.front());
    // Successive episodes start from different states.
    CHECK(first[0].observations.front() != first[1].observations.front());
    for (float v : first[0].observations.front())
      CHECK(std::abs(v) <= 0.05f);
  }
  SECTION("pendulum") {
    Pendulum a, b;
    const auto first = resets(a, 42);
    CHECK(resets(b, 42) == first);
    CHECK(resets(b, 43)[0].observations.front() != first[0].observations.front());
  }
  SECTION("pendulum resets cover theta in (-pi, pi) and theta_dot in (-1, 1)") {
    Pendulum env;
    env.seed(5);
    Eigen::VectorXf obs;
    double min_th = 10, max_th = -10, min_w = 10, max_w = -10;
    for (int i = 0; i < 500; ++i) {
      env.reset(obs);
      min_th = std::min(min_th, env.state().theta);
      max_th = std::max(max_th, env.state().theta);
      min_w = std::min(min_w, env.state().theta_dot);
      max_w = std::max(max_w, env.state().theta_dot);
    }
    CHECK(min_th >= -std::numbers::pi);
    CHECK(min_th < -2.8);
    CHECK(max_th < std::numbers::pi);
    CHECK(max_th > 2.8);
    CHECK(min_w >= -1.0);
    CHECK(min_w < -0.9);
    CHECK(max_w < 1.0);
    CHECK(max_w > 0.9);
  }
}

TEST_CASE("native: episodes end by termination or truncation", "[native]") {
  Eigen::VectorXf obs;
  bcpo::StepResult r;

  SECTION("cartpole pushed one way terminates") {
    CartPole env;
    env.seed(1);
    env.reset(obs);
    int steps = 0;
    do {
      step_with(env, 1.0f, r);
      ++steps;
      CHECK(r.reward == 1.0);
    } while (!r.done() && steps < 1000);
    CHECK(r.terminated);
    CHECK_FALSE(r.truncated);
    CHECK(steps < 100);
    CHECK(std::abs(env.state().theta) > CartPole::kThetaThreshold);
    CHECK_THAT(message_of<bcpo::Error>([&] { step_with(env, 0.0f, r); }),
               Catch::Contains("ended") && Catch::Contains("terminated"));

    // With the limit on that very step, both flags are set.
    CartPole limited(steps);
    limited.seed(1);
    limited.reset(obs);
    for (int i = 0; i < steps; ++i)
      step_with(limited, 1.0f, r);
    CHECK(r.terminated);
    CHECK(r.truncated);
  }
  SECTION("a balanced cartpole truncates at max_steps") {
    CartPole env(3);
    env.reset(obs);
    env.set_state({0.0, 0.0, 0.0, 0.0});  // an equilibrium: stays exactly upright
    for (int i = 1; i <= 3; ++i) {
      step_with(env, 0.0f, r);
      CHECK_FALSE(r.terminated);
      CHECK(r.truncated == (i == 3));
    }
  }
  SECTION("pendulum never terminates and truncates at max_steps") {
    Pendulum env;
    env.seed(2);
    for (int episode = 0; episode < 2; ++episode) {
      env.reset(obs);
      for (int i = 1; i <= 200; ++i) {
        step_with(env, 2.0f * static_cast<float>(std::sin(0.1 * i)), r);
        REQUIRE_FALSE(r.terminated);
        REQUIRE(r.truncated == (i == 200));
        REQUIRE(r.reward <= 0.0);
      }
      CHECK(env.steps() == 200);
      CHECK_THAT(message_of<bcpo::Error>([&] { step_with(env, 0.0f, r); }),
                 Catch::Contains("truncated"));
    }
  }
}

TEST_CASE("native: step refuses to run outside an episode or with a bad action", "[native]") {
  CartPole cartpole;
  Pendulum pendulum;
  bcpo::StepResult r;
  CHECK_THAT(message_of<bcpo::Error>([&] { step_with(cartpole, 0.0f, r); }),
             Catch::Contains("before the first reset"));
  CHECK_THROWS_AS(step_with(pendulum, 0.0f, r), bcpo::Error);

  Eigen::VectorXf obs;
  pendulum.reset(obs);
  const float two[2] = {0.0f, 0.0f};
  CHECK_THAT(message_of<bcpo::Error>([&] { pendulum.step(std::span<const float>(two, 2), r); }),
             Catch::Contains("2 values"));
  CHECK_THAT(message_of<bcpo::Error>([&] { step_with(pendulum, std::nanf(""), r); }),
             Catch::Contains("NaN"));
  // +-inf is just out of range: clipped like any other value.
  pendulum.set_state({0.3, 0.0});
  step_with(pendulum, std::numeric_limits<float>::infinity(), r);
  CHECK(r.reward == Approx(-(0.09 + 0.001 * 4.0)));
}

TEST_CASE("native: step does not allocate", "[native]") {
  Pendulum env;
  Eigen::VectorXf obs;
  bcpo::StepResult r;
  env.reset(obs);
  step_with(env, 0.5f, r);  // sizes the caller's vector once
  const float* data = r.observation.data();
  const long before = bcpo::test::heap_allocations();
  for (int i = 0; i < 50; ++i)
    step_with(env, 0.5f, r);
  CHECK(bcpo::test::heap_allocations() == before);
  CHECK(r.observation.data() == data);
}

TEST_CASE("native: the factory reads task and max_steps", "[native]") {
  const auto make = [](const std::string& yaml) {
    bcpo::ConfigNode node = bcpo::parse_yaml(yaml, "direct.yaml");
    return bcpo::native::make_env(bcpo::ConfigSection(node, "env"));
  };
  CHECK(make("task: pendulum\n")->info().max_steps == 200);
  CHECK(make("task: cartpole\n")->info().max_steps == 500);
  const auto env = make("task: cartpole\nmax_steps: 9\n");
  CHECK(env->info().task == "cartpole");
  CHECK(env->info().max_steps == 9);
  const auto msg = message_of<bcpo::ConfigError>([&] { make("task: acrobot\n"); });
  CHECK_THAT(msg, Catch::Contains("direct.yaml:1") && Catch::Contains("acrobot"));
  CHECK_THROWS_AS(make("task: pendulum\nmax_steps: 0\n"), bcpo::ConfigError);

  const auto schema = bcpo::native::config_schema();
  CHECK(schema.keys() == std::vector<std::string>{"task", "max_steps"});
  CHECK(schema.find("backend") == nullptr);
}

TEST_CASE("native: loads through the registry", "[native]") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto* record = registry.try_find(bcpo::PluginKind::env_backend, "native");
  REQUIRE(record != nullptr);
  CHECK(record->entry.version == "1.0.0");

  bcpo::ConfigNode node =
      bcpo::parse_yaml("backend: native\ntask: pendulum\nmax_steps: 50\n", "test.yaml");
  const auto env = registry.make_env(node);
  CHECK(env->info().backend == "native");
  CHECK(env->info().task == "pendulum");
  CHECK(env->info().max_steps == 50);
  Eigen::VectorXf obs;
  env->reset(obs);
  CHECK(obs.size() == 3);

  bcpo::ConfigNode plain = bcpo::parse_yaml("backend: native\n", "plain.yaml");
  CHECK(registry.make_env(plain)->info().task == "cartpole");

  bcpo::ConfigNode typo = bcpo::parse_yaml("backend: native\ntask: pendulm\n", "test.yaml");
  const auto msg = message_of<bcpo::ConfigError>([&] { (void)registry.make_env(typo); });
  CHECK_THAT(msg, Catch::Contains("test.yaml:2") && Catch::Contains("pendulum"));

  bcpo::ConfigNode zero = bcpo::parse_yaml("backend: native\nmax_steps: 0\n", "zero.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(zero); }),
             Catch::Contains("zero.yaml:2") && Catch::Contains("max_steps"));
}
