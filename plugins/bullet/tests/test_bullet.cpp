// Tests of the Bullet backend: the btMultiBody trees against MuJoCo's kinematics and masses, the
// physics quantities that must agree with MuJoCo (CartPole's fall time and pendulum period,
// HalfCheetah's rest height), contexts, determinism, the shared task rules on Bullet's state,
// errors, and loading the built plugin through the registry.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "message_of.hpp"
#include "rollout.hpp"
#include "task_rule_checks.hpp"

#include "bcpo/config.hpp"
#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bullet_env.hpp"

#ifdef BCPO_TEST_WITH_MUJOCO
#include "engine_checks.hpp"
#endif

namespace {

using bcpo::bullet::BulletEnv;
using bcpo::bullet::BulletWorld;
using bcpo::test::message_of;
using Catch::Matchers::Contains;

BulletEnv make(const std::string& task) {
  const auto& spec = bcpo::envs::task_spec(task);
  return BulletEnv(spec, bcpo::envs::default_params(spec));
}

std::unique_ptr<BulletEnv> make_with(const std::string& task, const std::string& extra_yaml) {
  bcpo::ConfigNode node = bcpo::parse_yaml("task: " + task + "\n" + extra_yaml, "test.yaml");
  bcpo::ConfigSection cfg(node, "env");
  auto env = bcpo::bullet::make_env(cfg);
  return std::unique_ptr<BulletEnv>(static_cast<BulletEnv*>(env.release()));
}

using bcpo::test::rollout;
using bcpo::test::Trajectory;

bcpo::Context with(const bcpo::Env& env, const std::string& feature, double value) {
  return bcpo::test::with_feature(env, feature, value);
}

}  // namespace

TEST_CASE("bullet: spaces of the six tasks equal the task specs", "[bullet]") {
  for (const auto& spec : bcpo::envs::all_tasks()) {
    INFO(spec.name);
    BulletEnv env = make(spec.name);
    const auto& info = env.info();
    CHECK(info.backend == "bullet");
    CHECK(info.task == spec.name);
    CHECK(info.observation_space.dim() == spec.obs_dim);
    CHECK(info.action_space.dim() == spec.act_dim);
    CHECK(info.dt == Approx(spec.dt()));
    CHECK(info.max_steps == spec.max_steps);
    Eigen::VectorXf obs;
    env.reset(obs);
    REQUIRE(obs.size() == static_cast<Eigen::Index>(spec.obs_dim));
    CHECK(obs.allFinite());
    bcpo::StepResult r;
    std::vector<float> a(spec.act_dim, 0.1f);
    env.step(a, r);
    CHECK(r.observation.allFinite());
    CHECK(std::isfinite(r.reward));
  }
}

#ifdef BCPO_TEST_WITH_MUJOCO
TEST_CASE("bullet: the trees have MuJoCo's kinematics and masses", "[bullet]") {
  for (const auto& spec : bcpo::envs::all_tasks()) {
    INFO(spec.name);
    const auto m = bcpo::test::mujoco_compile(spec.name);
    bcpo::test::MjDataPtr d(mj_makeData(m.get()));
    BulletWorld world(bcpo::envs::task_model(spec.name), {});
    CHECK(world.total_mass() == Approx(mj_getTotalmass(m.get())).epsilon(1e-9));
    bcpo::Rng rng = bcpo::Rng::derive(7, "bullet-fk");
    for (int trial = 0; trial < 5; ++trial) {
      INFO("trial " << trial);
      std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(static_cast<std::size_t>(m->nv));
      for (auto& q : qpos)
        q += rng.uniform(-0.4, 0.4);
      for (auto& v : qvel)
        v = rng.uniform(-1.0, 1.0);
      std::copy(qpos.begin(), qpos.end(), d->qpos);
      std::copy(qvel.begin(), qvel.end(), d->qvel);
      mj_forward(m.get(), d.get());
      world.set_state(qpos, qvel);
      // The state comes back (a free root's quaternion normalized).
      std::vector<double> q2(qpos.size()), v2(qvel.size());
      world.get_state(q2, v2);
      mj_normalizeQuat(m.get(), qpos.data());
      for (std::size_t i = 0; i < qpos.size(); ++i)
        CHECK(q2[i] == Approx(qpos[i]).margin(1e-9));
      for (std::size_t i = 0; i < qvel.size(); ++i)
        CHECK(v2[i] == Approx(qvel[i]).margin(1e-9));
      for (int b = 1; b < m->nbody; ++b) {
        INFO("body " << b);
        const auto pose = world.body_pose(b);
        // The 6-D velocity of the body's centre of mass (mj_objectVelocity, world frame).
        mjtNum velocity[6];
        mj_objectVelocity(m.get(), d.get(), mjOBJ_BODY, b, velocity, 0);
        for (int k = 0; k < 3; ++k) {
          CHECK(pose.origin[k] == Approx(d->xpos[3 * b + k]).margin(1e-9));
          CHECK(pose.com[k] == Approx(d->xipos[3 * b + k]).margin(1e-9));
          for (int c = 0; c < 3; ++c)
            CHECK(pose.rotation[k][c] == Approx(d->xmat[9 * b + 3 * k + c]).margin(1e-9));
          CHECK(pose.angular[k] == Approx(velocity[k]).margin(1e-9));
          CHECK(pose.com_velocity[k] == Approx(velocity[3 + k]).margin(1e-9));
        }
      }
    }
  }
}

TEST_CASE("bullet: humanoid's cinert and cvel blocks equal MuJoCo's at the same state",
          "[bullet]") {
  // Both are functions of the state alone (qfrc_actuator and cfrc_ext depend on the step).
  const auto m = bcpo::test::mujoco_compile("humanoid");
  bcpo::test::MjDataPtr d(mj_makeData(m.get()));
  BulletEnv env = make("humanoid");
  Eigen::VectorXf obs;
  env.reset(obs);
  bcpo::Rng rng = bcpo::Rng::derive(4, "bullet-humanoid");
  std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(static_cast<std::size_t>(m->nv));
  for (auto& q : qpos)
    q += rng.uniform(-0.3, 0.3);
  for (auto& v : qvel)
    v = rng.uniform(-1.0, 1.0);
  mj_normalizeQuat(m.get(), qpos.data());
  std::copy(qpos.begin(), qpos.end(), d->qpos);
  std::copy(qvel.begin(), qvel.end(), d->qvel);
  mj_forward(m.get(), d.get());
  env.set_state(qpos, qvel);
  env.observe(obs);
  const int cinert = (m->nq - 2) + m->nv;  // after qpos[2:] and qvel
  const int cvel = cinert + 10 * m->nbody;
  for (int i = 0; i < 10 * m->nbody; ++i) {
    INFO("cinert[" << i << "]");
    CHECK(obs[cinert + i] == Approx(d->cinert[i]).margin(1e-5));
  }
  for (int i = 0; i < 6 * m->nbody; ++i) {
    INFO("cvel[" << i << "]");
    CHECK(obs[cvel + i] == Approx(d->cvel[i]).margin(1e-5));
  }
}

TEST_CASE("bullet: cartpole falls and swings as MuJoCo's", "[bullet]") {
  // Time for the pole to fall from 0.1 rad to 12 degrees under zero force: within 5%.
  BulletWorld world(bcpo::envs::task_model("cartpole"), {});
  const double mujoco_fall = bcpo::test::mujoco_fall_time(0.1);
  const double bullet_fall = bcpo::test::fall_time(world, 0.1);
  INFO("fall time: mujoco " << mujoco_fall << " s, bullet " << bullet_fall << " s");
  CHECK(bullet_fall == Approx(mujoco_fall).epsilon(0.05));
  // The small-oscillation period of the hanging pole with the cart held: within 2%, and both
  // near the rod's analytic period 2 pi sqrt(4 l / (3 g)).
  BulletWorld held(bcpo::test::held_cartpole(), {});
  const double mujoco_period = bcpo::test::mujoco_hanging_period();
  const double bullet_period = bcpo::test::hanging_period(held);
  INFO("period: mujoco " << mujoco_period << " s, bullet " << bullet_period << " s");
  CHECK(bullet_period == Approx(mujoco_period).epsilon(0.02));
  CHECK(mujoco_period ==
        Approx(2 * std::numbers::pi * std::sqrt(4 * 0.5 / (3 * 9.8))).epsilon(0.01));
}

TEST_CASE("bullet: joint dynamics follow MuJoCo's in free flight", "[bullet]") {
  // No gravity, the floor far away and joint limits off (MuJoCo's are soft, Bullet's are not):
  // the same torques for 0.2 s must move every joint as on MuJoCo, armature (as rotors),
  // damping and stiffness included. Walker2d's light legs flail chaotically under larger
  // torques, so it gets gentler ones.
  const std::pair<const char*, double> cases[] = {
      {"hopper", 0.1}, {"walker2d", 0.01}, {"halfcheetah", 0.1}, {"ant", 0.1}, {"humanoid", 0.1}};
  for (const auto& [task, scale] : cases) {
    INFO(task);
    const auto flight = bcpo::test::free_flight(task, scale, [](const bcpo::envs::TaskModel& m) {
      return std::make_unique<BulletWorld>(m, bcpo::bullet::WorldOptions{});
    });
    INFO("largest joint difference " << flight.error << " rad, largest motion " << flight.motion
                                     << " rad");
    CHECK(flight.motion > 0.005);
    CHECK(flight.error < 0.06 * flight.motion);  // measured: 1.1% to 5.3% (ant)
  }
}

TEST_CASE("bullet: the walkers come to rest as on MuJoCo", "[bullet]") {
  // From qpos0 under zero action for 5 s: the torso height each engine settles to. HalfCheetah
  // stands on its legs and must rest within 2 cm of MuJoCo's; the others fall over, and their
  // heights are reported (plugins/bullet/README.md). All must be at rest.
  for (const std::string task : {"hopper", "walker2d", "halfcheetah", "ant", "humanoid"}) {
    INFO(task);
    BulletWorld world(bcpo::envs::task_model(task), {});
    const auto bullet = bcpo::test::rest(world, 5.0);
    const double mujoco = bcpo::test::mujoco_rest_height(task, 5.0);
    WARN(task << " rest height: mujoco " << mujoco << ", bullet " << bullet.height);
    if (task == "halfcheetah")
      CHECK(std::abs(bullet.height - mujoco) < 0.02);
    CHECK(bullet.speed < 0.1);
  }
}
#endif

TEST_CASE("bullet: kappa scales every mass at the next reset", "[bullet]") {
  for (const std::string task : {"hopper", "ant", "humanoid"}) {
    INFO(task);
    BulletEnv env = make(task);
    const double m1 = env.world().total_mass();
    CHECK(env.total_mass() == Approx(m1));
    env.set_context(with(env, "kappa", 2.0));
    CHECK(env.world().total_mass() == Approx(m1));  // not before the reset
    Eigen::VectorXf obs;
    env.reset(obs);
    CHECK(env.world().total_mass() == Approx(2 * m1).epsilon(1e-12));
    CHECK(env.total_mass() == Approx(2 * m1).epsilon(1e-12));
    CHECK(env.context_applications() == 1);
    env.reset(obs);  // the same context: the world is kept
    CHECK(env.context_applications() == 1);
  }
}

TEST_CASE("bullet: each cartpole feature changes a fixed-action trajectory", "[bullet]") {
  BulletEnv env = make("cartpole");
  bcpo::test::check_features_change_trajectory(env);
}

TEST_CASE("bullet: the same seed gives the same trajectories, another seed another reset",
          "[bullet]") {
  for (const std::string task : {"cartpole", "hopper", "ant"}) {
    INFO(task);
    BulletEnv a = make(task), b = make(task);
    bcpo::test::check_seeding(a, b);
  }
}

TEST_CASE("bullet: rewards and termination follow the task rules on Bullet's state", "[bullet]") {
  BulletEnv hopper = make("hopper");
  bcpo::test::check_hopper_rules(hopper);
  BulletEnv cartpole = make("cartpole");
  bcpo::test::check_cartpole_rules(cartpole);
}

TEST_CASE("bullet: the step contract and bad input", "[bullet]") {
  BulletEnv env = make("walker2d");
  // A blown-up simulation ends with the task, the step and the context.
  auto wild = make_with("halfcheetah", "reset_noise_scale: 1e300\n");
  CHECK_THAT(bcpo::test::check_step_contract(env, *wild, 2), Contains("at step 1"));
  CHECK_THAT(message_of<std::exception>([] { make_with("hopper", "solver_iterations: 0\n"); }),
             Contains("test.yaml:2"));
  CHECK_THAT(message_of<std::exception>([] { make_with("cartpole", "healthy_reward: 1\n"); }),
             Contains("cartpole has no healthy reward"));
}

TEST_CASE("bullet: the plugin loads through the registry", "[bullet]") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto* record = registry.try_find(bcpo::PluginKind::env_backend, "bullet");
  REQUIRE(record != nullptr);
  CHECK_THAT(record->entry.description, Contains("hopper"));
  bcpo::ConfigNode node = bcpo::parse_yaml("backend: bullet\ntask: hopper\n", "env.yaml");
  auto env = registry.make_env(node);
  CHECK(env->info().backend == "bullet");
  Eigen::VectorXf obs;
  env->reset(obs);
  CHECK(obs.size() == 11);
  bcpo::ConfigNode bad =
      bcpo::parse_yaml("backend: bullet\ntask: hopper\nsolver_iterations: -1\n", "env.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(bad); }),
             Contains("env.yaml:3") && Contains("solver_iterations"));
}
