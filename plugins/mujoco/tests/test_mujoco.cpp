// Tests of the MuJoCo backend: spaces, masses, rewards and terminations against hand-computed
// values on constructed states, the context's effect on the physics, determinism, errors, and
// loading the built plugin through the registry.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "message_of.hpp"
#include "rollout.hpp"

#include "bcpo/config.hpp"
#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "mujoco_env.hpp"

// Every operator new counted, so a test can check that step() does not allocate.
#include "counting_new.hpp"

namespace {

using bcpo::mujoco::MujocoEnv;
using Catch::Matchers::Contains;

using bcpo::test::message_of;

MujocoEnv make(const std::string& task) {
  const auto& spec = bcpo::envs::task_spec(task);
  return MujocoEnv(spec, bcpo::envs::default_params(spec));
}

std::unique_ptr<MujocoEnv> make_with(const std::string& task, const std::string& extra_yaml) {
  bcpo::ConfigNode node = bcpo::parse_yaml("task: " + task + "\n" + extra_yaml, "test.yaml");
  bcpo::ConfigSection cfg(node, "env");
  auto env = bcpo::mujoco::make_env(cfg);
  return std::unique_ptr<MujocoEnv>(static_cast<MujocoEnv*>(env.release()));
}

using bcpo::test::rollout;
using bcpo::test::Trajectory;

bcpo::Context with(const bcpo::Env& env, const std::string& feature, double value) {
  return bcpo::test::with_feature(env, feature, value);
}

// Mass of a capsule of radius r and half-length h at density rho.
double capsule_mass(double rho, double r, double h) {
  const double pi = std::numbers::pi;
  return rho * (pi * r * r * 2 * h + 4.0 / 3.0 * pi * r * r * r);
}

std::vector<double> qpos_of(const MujocoEnv& env) {
  return {env.data()->qpos, env.data()->qpos + env.model()->nq};
}
std::vector<double> qvel_of(const MujocoEnv& env) {
  return {env.data()->qvel, env.data()->qvel + env.model()->nv};
}

}  // namespace

TEST_CASE("mujoco: spaces, frame skip and time limits of the six tasks", "[mujoco]") {
  struct Expected {
    const char* task;
    std::size_t obs, act;
    int frame_skip;
    double dt;
    int max_steps;
    float high;
  };
  const Expected expected[] = {
      {"cartpole", 4, 1, 2, 0.02, 500, 1.0f},    {"hopper", 11, 3, 4, 0.008, 1000, 1.0f},
      {"walker2d", 17, 6, 4, 0.008, 1000, 1.0f}, {"halfcheetah", 17, 6, 5, 0.05, 1000, 1.0f},
      {"ant", 27, 8, 5, 0.05, 1000, 1.0f},       {"humanoid", 376, 17, 5, 0.015, 1000, 0.4f},
  };
  REQUIRE(bcpo::envs::all_tasks().size() == 6);
  for (const auto& e : expected) {
    INFO(e.task);
    const MujocoEnv env = make(e.task);
    const auto& info = env.info();
    CHECK(info.backend == "mujoco");
    CHECK(info.task == e.task);
    CHECK(info.observation_space.dim() == e.obs);
    CHECK(info.action_space.dim() == e.act);
    CHECK(info.action_space.high[0] == e.high);
    CHECK(info.action_space.low[0] == -e.high);
    CHECK(info.frame_skip == e.frame_skip);
    CHECK(info.dt == Approx(e.dt).epsilon(1e-12));
    CHECK(info.max_steps == e.max_steps);
    std::size_t layout = 0;
    for (const auto& block : env.spec().obs_layout)
      layout += block.size;
    CHECK(layout == e.obs);
    // The MJCF file's option matches the spec's timestep.
    CHECK(env.model()->opt.timestep * info.frame_skip == Approx(e.dt).epsilon(1e-12));
  }
  CHECK(bcpo::envs::task_names() == std::vector<std::string>{"cartpole", "hopper", "walker2d",
                                                             "halfcheetah", "ant", "humanoid"});
  CHECK_THROWS_WITH(bcpo::envs::task_spec("hoper"), Contains("did you mean 'hopper'"));
}

TEST_CASE("mujoco: the models are embedded and load from memory", "[mujoco]") {
  CHECK(bcpo::envs::embedded_mjcf().size() == 6);
  for (const auto& m : bcpo::envs::embedded_mjcf()) {
    INFO(std::string(m.task));
    CHECK(m.xml.find("<mujoco") != std::string_view::npos);
    CHECK(bcpo::mujoco::load_task_model(m.task) != nullptr);
  }
  CHECK_THROWS_WITH(bcpo::mujoco::load_model_from_text("bad.xml", "<mujoco><worldbody>"),
                    Contains("bad.xml"));
}

TEST_CASE("mujoco: total masses at kappa = 1 match the MJCF by hand", "[mujoco]") {
  // Hopper: four capsules of density 1000 (radius, half-length).
  const double hopper = capsule_mass(1000, 0.05, 0.2) + capsule_mass(1000, 0.05, 0.225) +
                        capsule_mass(1000, 0.04, 0.25) + capsule_mass(1000, 0.06, 0.195);
  CHECK(hopper == Approx(15.8200134).epsilon(1e-7));
  CHECK(make("hopper").total_mass() == Approx(hopper).epsilon(1e-12));
  // Walker2d: torso and two legs of thigh, leg and a 0.2 m foot (half-length 0.1).
  const double walker = capsule_mass(1000, 0.05, 0.2) +
                        2 * (capsule_mass(1000, 0.05, 0.225) + capsule_mass(1000, 0.04, 0.25) +
                             capsule_mass(1000, 0.06, 0.1));
  CHECK(make("walker2d").total_mass() == Approx(walker).epsilon(1e-12));
  // HalfCheetah: the compiler rescales to 14 kg.
  CHECK(make("halfcheetah").total_mass() == Approx(14.0).epsilon(1e-12));
  // Ant: a sphere of radius 0.25 and 12 capsules of radius 0.08 at density 5: four struts and
  // four thighs of length 0.2 sqrt 2, four ankles of length 0.4 sqrt 2.
  const double pi = std::numbers::pi;
  const double ant = 5 * 4.0 / 3.0 * pi * std::pow(0.25, 3) +
                     8 * capsule_mass(5, 0.08, 0.1 * std::sqrt(2.0)) +
                     4 * capsule_mass(5, 0.08, 0.2 * std::sqrt(2.0));
  CHECK(make("ant").total_mass() == Approx(ant).epsilon(1e-12));
  CHECK(ant == Approx(0.91088).epsilon(1e-4));
  // Humanoid: summed from the model's geoms (fromto capsules and spheres), 42.116 kg.
  CHECK(make("humanoid").total_mass() == Approx(42.1160305).epsilon(1e-8));
  CHECK(make("cartpole").total_mass() == Approx(1.1).epsilon(1e-12));
  // total_mass() is the sum of the model's body masses.
  for (const auto& name : bcpo::envs::task_names()) {
    MujocoEnv env = make(name);
    double sum = 0;
    for (int b = 0; b < env.model()->nbody; ++b)
      sum += env.model()->body_mass[b];
    CHECK(env.total_mass() == Approx(sum).epsilon(1e-12));
  }
}

TEST_CASE("mujoco: hopper reward and termination on constructed states", "[mujoco]") {
  MujocoEnv env = make("hopper");
  Eigen::VectorXf obs;
  env.reset(obs);
  std::vector<double> qpos{0.0, 1.25, 0.0, 0.0, 0.0, 0.0};
  std::vector<double> qvel{0.5, 0.0, 0.0, 0.0, 0.0, 0.0};
  env.set_state(qpos, qvel);
  env.observe(obs);
  // obs = qpos[1:], qvel
  CHECK(obs[0] == 1.25f);
  CHECK(obs[5] == 0.5f);

  const std::vector<float> a{0.5f, -0.2f, 0.1f};
  bcpo::StepResult r;
  const double x_before = env.data()->qpos[0];
  env.step(a, r);
  const double x_after = env.data()->qpos[0];
  const double velocity = (x_after - x_before) / 0.008;
  const double ctrl_cost = 1e-3 * (0.25 + 0.04 + 0.01);
  CHECK(velocity > 0.4);
  CHECK(r.reward == Approx(velocity + 1.0 - ctrl_cost).epsilon(1e-6));
  CHECK(env.last_reward_terms().ctrl_cost == Approx(ctrl_cost).epsilon(1e-6));
  CHECK(env.last_reward_terms().healthy_reward == 1.0);
  CHECK_FALSE(r.terminated);
  CHECK_FALSE(r.truncated);

  // Tilted past 0.2 rad: unhealthy, terminated, no healthy reward.
  env.reset(obs);
  qpos[2] = 0.25;
  qvel.assign(6, 0.0);
  env.set_state(qpos, qvel);
  CHECK_FALSE(env.healthy());
  const double xb = env.data()->qpos[0];
  env.step(std::vector<float>{0.0f, 0.0f, 0.0f}, r);
  CHECK(r.terminated);
  CHECK_FALSE(r.truncated);
  CHECK(env.last_reward_terms().healthy_reward == 0.0);
  CHECK(r.reward == Approx((env.data()->qpos[0] - xb) / 0.008).margin(1e-9));
  CHECK_THROWS_WITH(env.step(std::vector<float>{0.0f, 0.0f, 0.0f}, r),
                    Contains("after the episode ended (terminated"));

  // Too low (z <= 0.7) is unhealthy too; a state element beyond 100 as well.
  env.reset(obs);
  qpos[2] = 0.0;
  qpos[1] = 0.69;
  env.set_state(qpos, qvel);
  CHECK_FALSE(env.healthy());
  qpos[1] = 1.25;
  qvel[3] = 150.0;
  env.set_state(qpos, qvel);
  CHECK_FALSE(env.healthy());
  qvel[3] = 0.0;
  env.set_state(qpos, qvel);
  CHECK(env.healthy());
}

TEST_CASE("mujoco: healthy reward only while healthy, terminate_when_unhealthy false", "[mujoco]") {
  auto env = make_with("hopper", "terminate_when_unhealthy: false\nhealthy_reward: 2.5\n");
  Eigen::VectorXf obs;
  env->reset(obs);
  bcpo::StepResult r;
  const std::vector<float> zero(3, 0.0f);
  env->step(zero, r);
  CHECK(env->last_reward_terms().healthy_reward == 2.5);
  std::vector<double> qpos{0.0, 1.25, 0.5, 0.0, 0.0, 0.0};
  env->set_state(qpos, std::vector<double>(6, 0.0));
  env->step(zero, r);
  CHECK_FALSE(r.terminated);
  CHECK(env->last_reward_terms().healthy_reward == 0.0);
  CHECK_FALSE(env->last_reward_terms().healthy);

  // Walker2d: healthy while 0.8 < z < 2 and |angle| < 1.
  MujocoEnv walker = make("walker2d");
  walker.reset(obs);
  std::vector<double> wq(9, 0.0);
  wq[1] = 1.25;
  walker.set_state(wq, std::vector<double>(9, 0.0));
  CHECK(walker.healthy());
  wq[2] = 1.01;
  walker.set_state(wq, std::vector<double>(9, 0.0));
  CHECK_FALSE(walker.healthy());
  wq[2] = 0.0;
  wq[1] = 2.01;
  walker.set_state(wq, std::vector<double>(9, 0.0));
  CHECK_FALSE(walker.healthy());
}

TEST_CASE("mujoco: halfcheetah never terminates, control cost of a known action", "[mujoco]") {
  auto env = make_with("halfcheetah", "max_steps: 30\n");
  Eigen::VectorXf obs;
  env->reset(obs);
  // Upside down.
  std::vector<double> qpos(9, 0.0);
  qpos[2] = std::numbers::pi;
  env->set_state(qpos, std::vector<double>(9, 0.0));
  CHECK(env->healthy());
  // An action partly outside the bounds: clipped before the cost.
  const std::vector<float> a{0.5f, -0.5f, 2.0f, 0.0f, 0.0f, 0.25f};
  const double cost = 0.1 * (0.25 + 0.25 + 1.0 + 0.0625);
  bcpo::StepResult r;
  for (int i = 0; i < 30; ++i) {
    const double xb = env->data()->qpos[0];
    env->step(a, r);
    const double v = (env->data()->qpos[0] - xb) / 0.05;
    CHECK(env->last_reward_terms().ctrl_cost == Approx(cost).epsilon(1e-12));
    CHECK(r.reward == Approx(v - cost).epsilon(1e-9));
    CHECK_FALSE(r.terminated);
    CHECK(r.truncated == (i == 29));
  }
  // obs = qpos[1:] (8), qvel (9), unclipped.
  CHECK(obs.size() == 17);
  CHECK(r.observation[8] == static_cast<float>(env->data()->qvel[0]));
}

TEST_CASE("mujoco: ant and humanoid health and observations", "[mujoco]") {
  MujocoEnv ant = make("ant");
  Eigen::VectorXf obs;
  ant.reset(obs);
  CHECK(obs[0] == static_cast<float>(ant.data()->qpos[2]));  // torso z first
  CHECK(obs[13] == static_cast<float>(ant.data()->qvel[0]));
  std::vector<double> q = qpos_of(ant);
  q[2] = 1.0;  // inclusive bound
  ant.set_state(q, qvel_of(ant));
  CHECK(ant.healthy());
  q[2] = 1.0001;
  ant.set_state(q, qvel_of(ant));
  CHECK_FALSE(ant.healthy());
  q[2] = 0.2;
  ant.set_state(q, qvel_of(ant));
  CHECK(ant.healthy());
  q[2] = 0.19;
  ant.set_state(q, qvel_of(ant));
  CHECK_FALSE(ant.healthy());

  MujocoEnv humanoid = make("humanoid");
  humanoid.reset(obs);
  CHECK(humanoid.healthy());  // starts at z = 1.4
  // Forward reward from the centre of mass; contact forces appear once the feet land.
  bcpo::StepResult r;
  const std::vector<float> zero(17, 0.0f);
  bool contact_forces = false;
  for (int i = 0; i < 40 && !r.done(); ++i) {
    humanoid.step(zero, r);
    const auto& t = humanoid.last_reward_terms();
    CHECK(r.reward == Approx(1.25 * t.forward_velocity + t.healthy_reward).margin(1e-9));
    float s = 0;
    for (int k = 376 - 84; k < 376; ++k)
      s += std::abs(r.observation[k]);
    contact_forces = contact_forces || s > 0;
  }
  CHECK(contact_forces);
  std::vector<double> hq = qpos_of(humanoid);
  hq[2] = 0.99;
  humanoid.set_state(hq, qvel_of(humanoid));
  CHECK_FALSE(humanoid.healthy());
}

TEST_CASE("mujoco: cartpole matches the classic CartPole equations", "[mujoco]") {
  MujocoEnv env = make("cartpole");
  Eigen::VectorXf obs;
  // The accelerations MuJoCo computes are those of Gymnasium's formulas, for every context.
  const double contexts[][3] = {{0.1, 0.5, 1.0}, {0.3, 1.2, 0.6}, {0.02, 0.1, 4.0}};
  for (const auto& c : contexts) {
    env.set_context(bcpo::Context{{c[0], c[1], c[2]}});
    env.reset(obs);
    const double mp = c[0], l = c[1], mc = c[2];
    CHECK(env.total_mass() == Approx(mp + mc));
    const double x = 0.3, x_dot = -0.4, theta = 0.15, theta_dot = 0.7, action = 0.6;
    env.set_state(std::vector<double>{x, theta}, std::vector<double>{x_dot, theta_dot});
    env.data()->ctrl[0] = action;
    mj_forward(env.model(), env.data());
    const double force = 10.0 * action;
    const double total = mp + mc;
    const double temp = (force + mp * l * theta_dot * theta_dot * std::sin(theta)) / total;
    const double thetaacc = (9.8 * std::sin(theta) - std::cos(theta) * temp) /
                            (l * (4.0 / 3.0 - mp * std::cos(theta) * std::cos(theta) / total));
    const double xacc = temp - mp * l * thetaacc * std::cos(theta) / total;
    INFO("context " << mp << " " << l << " " << mc);
    CHECK(env.data()->qacc[0] == Approx(xacc).epsilon(1e-9));
    CHECK(env.data()->qacc[1] == Approx(thetaacc).epsilon(1e-9));
  }
}

TEST_CASE("mujoco: cartpole episodes, thresholds and features", "[mujoco]") {
  MujocoEnv env = make("cartpole");
  Eigen::VectorXf obs;
  env.reset(obs);
  for (int i = 0; i < 4; ++i)
    CHECK(std::abs(obs[i]) <= 0.05f);
  bcpo::StepResult r;
  env.set_state(std::vector<double>{2.39, 0.0}, std::vector<double>{1.0, 0.0});
  env.step(std::vector<float>{1.0f}, r);
  CHECK(r.reward == 1.0);
  CHECK(r.terminated);  // x > 2.4
  env.reset(obs);
  env.set_state(std::vector<double>{0.0, 0.2}, std::vector<double>{0.0, 0.0});
  env.step(std::vector<float>{0.0f}, r);
  CHECK_FALSE(r.terminated);  // 11.5 degrees
  env.set_state(std::vector<double>{0.0, 0.21}, std::vector<double>{0.0, 0.0});
  env.step(std::vector<float>{0.0f}, r);
  CHECK(r.terminated);  // theta > 12 degrees = 0.2094 rad

  // Each feature changes the trajectory of the same seed and actions.
  env.seed(3);
  const Trajectory base = rollout(env, 40);
  for (const char* feature : {"pole_mass", "pole_length", "cart_mass"}) {
    INFO(feature);
    const double d =
        env.info().context_space[env.info().context_space.index_of(feature)].default_value;
    env.set_context(with(env, feature, 1.8 * d));
    env.seed(3);
    const Trajectory changed = rollout(env, 40);
    CHECK(changed.observations[0] == base.observations[0]);  // the same reset
    CHECK_FALSE(changed == base);
    env.set_context(env.info().context_space.defaults());
  }
  // pole_length moves the geom, the centre of mass and the inertia together.
  env.set_context(with(env, "pole_length", 0.8));
  env.reset(obs);
  const mjModel* m = env.model();
  const int pole = mj_name2id(m, mjOBJ_BODY, "pole");
  const int geom = mj_name2id(m, mjOBJ_GEOM, "pole_geom");
  CHECK(m->geom_size[3 * geom + 1] == Approx(0.8));
  CHECK(m->geom_pos[3 * geom + 2] == Approx(0.8));
  CHECK(m->body_ipos[3 * pole + 2] == Approx(0.8));
  CHECK(m->body_inertia[3 * pole] == Approx(0.1 * 1.6 * 1.6 / 12));
  env.set_context(env.info().context_space.defaults());
  env.seed(3);
  CHECK(rollout(env, 40) == base);  // defaults restore the exact physics
}

TEST_CASE("mujoco: kappa scales every mass and inertia at the next reset", "[mujoco]") {
  for (const char* task : {"hopper", "halfcheetah", "ant", "humanoid", "walker2d"}) {
    INFO(task);
    MujocoEnv env = make(task);
    const double m1 = env.total_mass();
    const std::vector<double> inertia(env.model()->body_inertia,
                                      env.model()->body_inertia + 3 * env.model()->nbody);
    const std::vector<double> invweight(env.model()->dof_invweight0,
                                        env.model()->dof_invweight0 + env.model()->nv);
    env.seed(5);
    const Trajectory base = rollout(env, 60);

    env.set_context(with(env, "kappa", 2.0));
    env.seed(5);
    const Trajectory heavy = rollout(env, 60);
    CHECK(env.context().values[0] == 2.0);
    CHECK(env.total_mass() == Approx(2 * m1).epsilon(1e-12));
    double sum = 0;
    for (int b = 0; b < env.model()->nbody; ++b) {
      sum += env.model()->body_mass[b];
      for (int k = 0; k < 3; ++k)
        CHECK(env.model()->body_inertia[3 * b + k] == Approx(2 * inertia[3 * b + k]));
    }
    CHECK(sum == Approx(2 * m1).epsilon(1e-12));
    // The same reset state (Humanoid's cinert, after qpos and qvel, depends on the masses).
    const std::size_t n = std::min<std::size_t>(base.observations[0].size(), 45);
    CHECK(std::equal(base.observations[0].begin(), base.observations[0].begin() + n,
                     heavy.observations[0].begin()));
    CHECK_FALSE(heavy == base);
    // The derived constants follow (mj_setConst): heavier bodies, smaller inverse weights.
    CHECK(env.model()->dof_invweight0[0] < invweight[0]);

    // Back to kappa = 1: exactly the compiled model again.
    env.set_context(env.info().context_space.defaults());
    env.seed(5);
    CHECK(rollout(env, 60) == base);
    for (int i = 0; i < env.model()->nv; ++i)
      CHECK(env.model()->dof_invweight0[i] == Approx(invweight[i]).epsilon(1e-12));
  }
}

TEST_CASE("mujoco: a context set during an episode waits for the next reset", "[mujoco]") {
  MujocoEnv env = make("hopper");
  Eigen::VectorXf obs;
  env.reset(obs);
  const double m1 = env.model()->body_mass[1];
  env.set_context(with(env, "kappa", 1.5));
  CHECK(env.context().values[0] == 1.0);  // the running episode's
  CHECK(env.model()->body_mass[1] == m1);
  bcpo::StepResult r;
  env.step(std::vector<float>(3, 0.0f), r);
  CHECK(env.model()->body_mass[1] == m1);
  env.reset(obs);
  CHECK(env.context().values[0] == 1.5);
  CHECK(env.model()->body_mass[1] == Approx(1.5 * m1));
  const int applications = env.context_applications();
  env.reset(obs);  // the same context: nothing recomputed
  CHECK(env.context_applications() == applications);
}

TEST_CASE("mujoco: invalid contexts are clear errors", "[mujoco]") {
  MujocoEnv env = make("hopper");
  const auto& space = env.info().context_space;
  REQUIRE(space.size() == 1);
  CHECK(space[0].name == "kappa");
  CHECK(space[0].valid == bcpo::Range{0.01, 10.0});
  CHECK(space[0].train == bcpo::Range{0.75, 2.0});
  CHECK(space[0].ood == bcpo::Range{0.5, 2.5});
  CHECK(space[0].extreme == bcpo::Range{0.1, 5.0});
  for (double bad : {0.0, -1.0, 0.005, 10.5, std::nan("")}) {
    INFO(bad);
    const auto msg = message_of<bcpo::ContextError>([&] { env.set_context({{bad}}); });
    CHECK_THAT(msg, Contains("kappa"));
  }
  CHECK_THROWS_AS(env.set_context(bcpo::Context{{1.0, 2.0}}), bcpo::ContextError);
  CHECK_THAT(message_of<bcpo::ContextError>([&] {
               (void)space.make({{"mass", 1.0}});
             }),
             Contains("mass") && Contains("kappa"));

  MujocoEnv cartpole = make("cartpole");
  const auto& cs = cartpole.info().context_space;
  CHECK(cs.defaults().values == std::vector<double>{0.1, 0.5, 1.0});
  CHECK(cs[1].train.low == Approx(0.375));
  CHECK(cs[1].train.high == Approx(1.0));
  CHECK(cs[2].valid.high == Approx(10.0));
  CHECK_THAT(message_of<bcpo::ContextError>(
                 [&] { cartpole.set_context(with(cartpole, "pole_length", 6.0)); }),
             Contains("pole_length"));
  CHECK_THAT(message_of<bcpo::ContextError>(
                 [&] { cartpole.set_context(with(cartpole, "cart_mass", 0.0)); }),
             Contains("cart_mass"));
  // The context stayed the default.
  CHECK(cartpole.context() == cs.defaults());
}

TEST_CASE("mujoco: the same seed gives the same trajectories, another seed another reset",
          "[mujoco]") {
  for (const char* task : {"hopper", "ant", "cartpole"}) {
    INFO(task);
    MujocoEnv a = make(task);
    MujocoEnv b = make(task);
    a.seed(11);
    b.seed(11);
    CHECK(rollout(a, 50) == rollout(b, 50));
    CHECK(rollout(a, 50) == rollout(b, 50));  // the second episode too
    b.seed(12);
    a.seed(11);
    CHECK_FALSE(rollout(a, 1).observations[0] == rollout(b, 1).observations[0]);
  }
  // Reset noise: within U(-s, s) for qpos (Hopper s = 5e-3).
  MujocoEnv hopper = make("hopper");
  hopper.seed(1);
  Eigen::VectorXf obs;
  hopper.reset(obs);
  CHECK(std::abs(obs[0] - 1.25f) <= 5e-3f);
  for (int i = 0; i < 11; ++i)
    CHECK(std::abs(obs[i] - (i == 0 ? 1.25f : 0.0f)) <= 5e-3f + 1e-6f);
  auto quiet = make_with("hopper", "reset_noise_scale: 0\n");
  quiet->reset(obs);
  CHECK(obs[0] == 1.25f);
  for (int i = 1; i < 11; ++i)
    CHECK(obs[i] == 0.0f);
}

TEST_CASE("mujoco: the step contract", "[mujoco]") {
  MujocoEnv env = make("walker2d");
  auto wild = make_with("halfcheetah", "reset_noise_scale: 1e300\n");
  bcpo::test::check_step_contract(env, *wild, 2);
  bcpo::StepResult r;
  Eigen::VectorXf obs;
  std::vector<float> a(6, 0.0f);
  a[2] = std::numeric_limits<float>::infinity();  // clipped, like any out-of-range value
  CHECK_NOTHROW(env.step(a, r));
  CHECK(env.data()->ctrl[2] == 1.0);

  auto short_env = make_with("walker2d", "max_steps: 3\nreset_noise_scale: 0\n");
  short_env->reset(obs);
  const std::vector<float> zero(6, 0.0f);
  for (int i = 0; i < 3; ++i)
    short_env->step(zero, r);
  CHECK(r.truncated);
  CHECK_FALSE(r.terminated);
  CHECK_THROWS_WITH(short_env->step(zero, r), Contains("truncated at step 3"));
}

TEST_CASE("mujoco: step() does not allocate", "[mujoco]") {
  for (const auto& name : bcpo::envs::task_names()) {
    INFO(name);
    MujocoEnv env = make(name);
    Eigen::VectorXf obs;
    env.reset(obs);
    bcpo::StepResult r;
    const std::vector<float> a(env.info().action_space.dim(), 0.1f);
    env.step(a, r);
    const float* data = r.observation.data();
    const long before = bcpo::test::heap_allocations();
    for (int i = 0; i < 3 && !r.done(); ++i)
      env.step(a, r);
    CHECK(bcpo::test::heap_allocations() == before);
    CHECK(r.observation.data() == data);
  }
}

TEST_CASE("mujoco: instabilities and MuJoCo errors surface as bcpo::Error", "[mujoco]") {
  MujocoEnv env = make("hopper");
  Eigen::VectorXf obs;
  env.reset(obs);
  std::vector<double> qvel(6, 0.0);
  qvel[3] = std::nan("");
  env.set_state(qpos_of(env), qvel);
  bcpo::StepResult r;
  CHECK_THROWS_WITH(env.step(std::vector<float>(3, 0.0f), r), Contains("unstable"));
  CHECK_THROWS_WITH(env.step(std::vector<float>(3, 0.0f), r), Contains("call reset() first"));
  env.reset(obs);  // recovers
  CHECK_NOTHROW(env.step(std::vector<float>(3, 0.0f), r));

  // mju_error no longer exits the process.
  bcpo::mujoco::install_mujoco_handlers();
  CHECK_THROWS_WITH(mju_error("deliberate"), Contains("MuJoCo error: deliberate"));
}

TEST_CASE("mujoco: raw physics mode follows the same trajectory", "[mujoco]") {
  for (const char* task : {"hopper", "humanoid"}) {
    INFO(task);
    const auto& spec = bcpo::envs::task_spec(task);
    MujocoEnv full(spec, bcpo::envs::default_params(spec), false);
    MujocoEnv raw(spec, bcpo::envs::default_params(spec), true);
    CHECK(raw.raw_physics());
    full.seed(2);
    raw.seed(2);
    Eigen::VectorXf obs;
    full.reset(obs);
    raw.reset(obs);
    bcpo::StepResult r;
    const std::vector<float> a(spec.act_dim, 0.05f);
    for (int i = 0; i < 5; ++i) {
      full.step(a, r);
      raw.step(a, r);
    }
    CHECK(qpos_of(full) == qpos_of(raw));
    CHECK(r.reward == 0.0);
  }
}

namespace {

// The MuJoCo world without its own Humanoid blocks and centre of mass: CoordinateEnv computes
// them from body_pose, actuator_forces and contact_wrench, as it does for the other engines.
class GenericBlocks final : public bcpo::envs::TaskPhysics {
 public:
  GenericBlocks(const bcpo::envs::TaskSpec& spec, const bcpo::envs::TaskModel& model)
      : world_(spec, model) {}
  const bcpo::envs::TaskModel& model() const override { return world_.model(); }
  void set_state(std::span<const double> q, std::span<const double> v) override {
    world_.set_state(q, v);
  }
  void get_state(std::span<double> q, std::span<double> v) const override {
    world_.get_state(q, v);
  }
  void step(std::span<const double> ctrl) override { world_.step(ctrl); }
  bcpo::envs::BodyPose body_pose(int body) const override { return world_.body_pose(body); }
  std::span<const double> actuator_forces() const override { return world_.actuator_forces(); }
  std::array<bcpo::envs::Vec3, 2> contact_wrench(int body) const override {
    return world_.contact_wrench(body);
  }
  bool set_context(const bcpo::Context& context) override { return world_.set_context(context); }
  void reset(std::span<const double> q, std::span<const double> v) override { world_.reset(q, v); }
  std::string divergence(std::span<const double> q, std::span<const double> v) const override {
    return world_.divergence(q, v);
  }

 private:
  bcpo::mujoco::MujocoWorld world_;
};

}  // namespace

TEST_CASE("mujoco: body poses and contact wrenches reproduce MuJoCo's Humanoid blocks",
          "[mujoco]") {
  const auto& spec = bcpo::envs::task_spec("humanoid");
  MujocoEnv native(spec, bcpo::envs::default_params(spec));
  bcpo::envs::CoordinateEnv generic("mujoco", spec, bcpo::envs::default_params(spec),
                                    [&spec](const bcpo::envs::TaskModel& model) {
                                      return std::make_unique<GenericBlocks>(spec, model);
                                    });
  for (double kappa : {1.0, 1.7}) {
    INFO("kappa " << kappa);
    native.set_context(with(native, "kappa", kappa));
    generic.set_context(with(generic, "kappa", kappa));
    native.seed(4);
    generic.seed(4);
    Eigen::VectorXf a, b;
    native.reset(a);
    generic.reset(b);
    bcpo::StepResult ra, rb;
    const std::vector<float> action(17, 0.2f);
    double contact = 0;
    for (int t = 0; t < 60 && !ra.done(); ++t) {
      native.step(action, ra);
      generic.step(action, rb);
      REQUIRE(rb.observation.size() == ra.observation.size());
      // The same physics; the blocks by other arithmetic (the reader's inertia tensors agree
      // with MuJoCo's to 1e-6). Not the world's cfrc_ext (292-297): mj_rnePostConstraint leaves
      // it zero, CoordinateEnv puts the reactions there.
      for (Eigen::Index k = 0; k < ra.observation.size(); ++k) {
        if (k >= 292 && k < 298)
          continue;
        INFO("step " << t << " observation " << k);
        CHECK(rb.observation[k] == Approx(ra.observation[k]).margin(1e-4).epsilon(1e-4));
      }
      CHECK(rb.reward == Approx(ra.reward).epsilon(1e-9));
      for (Eigen::Index k = 376 - 84; k < 376; ++k)
        contact += std::abs(ra.observation[k]);
    }
    CHECK(contact > 0);  // the feet landed: cfrc_ext was compared where it is not zero
  }
}

TEST_CASE("mujoco: config keys are validated per task", "[mujoco]") {
  auto env = make_with("ant",
                       "max_steps: 7\nctrl_cost_weight: 0.25\nhealthy_reward: 2\n"
                       "forward_reward_weight: 3\nreset_noise_scale: 0.05\n");
  CHECK(env->info().max_steps == 7);
  CHECK(env->params().ctrl_cost_weight == 0.25);
  CHECK(env->params().healthy_reward == 2.0);
  CHECK(env->params().forward_reward_weight == 3.0);
  CHECK(env->params().reset_noise_scale == 0.05);
  CHECK(make_with("humanoid", "")->params().forward_reward_weight == 1.25);
  CHECK(make_with("humanoid", "")->params().healthy_reward == 5.0);

  CHECK_THAT(
      message_of<bcpo::ConfigError>([] { (void)make_with("halfcheetah", "healthy_reward: 1\n"); }),
      Contains("test.yaml:2") && Contains("healthy_reward") && Contains("halfcheetah"));
  CHECK_THAT(message_of<bcpo::ConfigError>(
                 [] { (void)make_with("halfcheetah", "terminate_when_unhealthy: false\n"); }),
             Contains("terminate_when_unhealthy"));
  CHECK_THAT(
      message_of<bcpo::ConfigError>([] { (void)make_with("cartpole", "ctrl_cost_weight: 1\n"); }),
      Contains("ctrl_cost_weight"));
  CHECK_THAT(message_of<bcpo::ConfigError>(
                 [] { (void)make_with("cartpole", "forward_reward_weight: 1\n"); }),
             Contains("forward_reward_weight"));
  CHECK_THAT(
      message_of<bcpo::ConfigError>([] { (void)make_with("hopper", "reset_noise_scale: -1\n"); }),
      Contains("reset_noise_scale"));
  CHECK_THAT(message_of<bcpo::ConfigError>([] { (void)make_with("hopper", "max_steps: 0\n"); }),
             Contains("max_steps"));
}

TEST_CASE("mujoco: the plugin loads through the registry", "[mujoco]") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto* record = registry.try_find(bcpo::PluginKind::env_backend, "mujoco");
  REQUIRE(record != nullptr);
  CHECK(record->entry.version == "1.0.0");
  const std::pair<const char*, std::size_t> dims[] = {{"cartpole", 4},  {"hopper", 11},
                                                      {"walker2d", 17}, {"halfcheetah", 17},
                                                      {"ant", 27},      {"humanoid", 376}};
  for (const auto& [task, obs_dim] : dims) {
    INFO(task);
    bcpo::ConfigNode node =
        bcpo::parse_yaml(std::string("backend: mujoco\ntask: ") + task + "\n", "t.yaml");
    const auto env = registry.make_env(node);
    CHECK(env->info().backend == "mujoco");
    CHECK(env->info().observation_space.dim() == obs_dim);
    Eigen::VectorXf obs;
    env->reset(obs);
    CHECK(obs.size() == static_cast<Eigen::Index>(obs_dim));
    // The defaults are filled into the section.
    CHECK(node.find("terminate_when_unhealthy") != nullptr);
  }
  bcpo::ConfigNode typo = bcpo::parse_yaml("backend: mujoco\ntask: hoper\n", "t.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(typo); }),
             Contains("t.yaml:2") && Contains("hopper"));
  bcpo::ConfigNode missing = bcpo::parse_yaml("backend: mujoco\n", "t.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(missing); }),
             Contains("task"));
  bcpo::ConfigNode unknown =
      bcpo::parse_yaml("backend: mujoco\ntask: ant\nhealthy_rewrd: 1\n", "t.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(unknown); }),
             Contains("healthy_reward"));
}
