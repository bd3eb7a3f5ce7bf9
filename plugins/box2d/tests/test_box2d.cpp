// Tests of the Box2D backend: the planar bodies' masses and inertias against the engine-neutral
// model, kinematics and the physics quantities that must agree with MuJoCo (CartPole's fall time
// and pendulum period), rest heights, contexts, determinism, the shared task rules on Box2D's
// state, errors (the non-planar tasks refused), and loading the built plugin through the registry.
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
#include "box2d_env.hpp"

#ifdef BCPO_TEST_WITH_MUJOCO
#include "engine_checks.hpp"
#endif

namespace {

using bcpo::box2d::Box2dEnv;
using bcpo::box2d::Box2dWorld;
using bcpo::test::message_of;
using bcpo::test::rollout;
using bcpo::test::Trajectory;
using Catch::Matchers::Contains;

const std::vector<std::string> kPlanar{"cartpole", "hopper", "walker2d", "halfcheetah"};

Box2dEnv make(const std::string& task) {
  const auto& spec = bcpo::envs::task_spec(task);
  return Box2dEnv(spec, bcpo::envs::default_params(spec));
}

std::unique_ptr<bcpo::Env> make_with(const std::string& task, const std::string& extra_yaml) {
  bcpo::ConfigNode node = bcpo::parse_yaml("task: " + task + "\n" + extra_yaml, "test.yaml");
  bcpo::ConfigSection cfg(node, "env");
  return bcpo::box2d::make_env(cfg);
}

}  // namespace

TEST_CASE("box2d: spaces of the planar tasks equal the task specs", "[box2d]") {
  for (const auto& task : kPlanar) {
    INFO(task);
    const auto& spec = bcpo::envs::task_spec(task);
    Box2dEnv env = make(task);
    const auto& info = env.info();
    CHECK(info.backend == "box2d");
    CHECK(info.observation_space.dim() == spec.obs_dim);
    CHECK(info.action_space.dim() == spec.act_dim);
    CHECK(info.dt == Approx(spec.dt()));
    Eigen::VectorXf obs;
    env.reset(obs);
    REQUIRE(obs.size() == static_cast<Eigen::Index>(spec.obs_dim));
    CHECK(obs.allFinite());
    bcpo::StepResult r;
    env.step(std::vector<float>(spec.act_dim, 0.1f), r);
    CHECK(r.observation.allFinite());
  }
  for (const std::string task : {"ant", "humanoid"}) {
    const std::string message = message_of<bcpo::ConfigError>([&] { make_with(task, ""); });
    CHECK_THAT(message, Contains("test.yaml:1"));
    CHECK_THAT(message, Contains("cartpole, hopper, walker2d, halfcheetah"));
  }
}

TEST_CASE("box2d: masses and inertias about y are the model's, and kappa scales them", "[box2d]") {
  for (const auto& task : kPlanar) {
    INFO(task);
    const auto& model = bcpo::envs::task_model(task);
    const Box2dWorld world(model, {});
    for (std::size_t b = 1; b < model.bodies.size(); ++b) {
      INFO(model.bodies[b].name);
      const auto& body = model.bodies[b];
      // Box2D holds float32.
      CHECK(world.body_mass(static_cast<int>(b)) == Approx(body.mass).epsilon(1e-6));
      CHECK(world.body_inertia(static_cast<int>(b)) ==
            Approx(body.inertia[1][1]).epsilon(1e-5).margin(1e-9));
      const auto pose = world.body_pose(static_cast<int>(b));
      const auto com = bcpo::envs::rotate(body.world_quat, body.com);
      CHECK(pose.com[0] == Approx(body.world_pos[0] + com[0]).margin(1e-6));
      CHECK(pose.com[2] == Approx(body.world_pos[2] + com[2]).margin(1e-6));
    }
    CHECK(world.total_mass() == Approx(model.total_mass()).epsilon(1e-6));
  }
  for (const std::string task : {"hopper", "halfcheetah"}) {
    Box2dEnv env = make(task);
    const double m1 = env.world().total_mass();
    env.set_context(bcpo::test::with_feature(env, "kappa", 2.0));
    Eigen::VectorXf obs;
    env.reset(obs);
    CHECK(env.world().total_mass() == Approx(2 * m1).epsilon(1e-6));
    CHECK(env.total_mass() == Approx(2 * m1).epsilon(1e-6));
  }
}

TEST_CASE("box2d: a state set is the state read back", "[box2d]") {
  for (const auto& task : kPlanar) {
    INFO(task);
    const auto& model = bcpo::envs::task_model(task);
    Box2dWorld world(model, {});
    bcpo::Rng rng = bcpo::Rng::derive(5, "box2d-state");
    std::vector<double> qpos(model.qpos0), qvel(static_cast<std::size_t>(model.nv));
    for (auto& q : qpos)
      q += rng.uniform(-0.3, 0.3);
    for (auto& v : qvel)
      v = rng.uniform(-1.0, 1.0);
    world.set_state(qpos, qvel);
    std::vector<double> q2(qpos.size()), v2(qvel.size());
    world.get_state(q2, v2);
    for (std::size_t i = 0; i < qpos.size(); ++i)
      CHECK(q2[i] == Approx(qpos[i]).margin(1e-5));
    for (std::size_t i = 0; i < qvel.size(); ++i)
      CHECK(v2[i] == Approx(qvel[i]).margin(1e-5));
  }
}

#ifdef BCPO_TEST_WITH_MUJOCO
TEST_CASE("box2d: the bodies have MuJoCo's planar kinematics", "[box2d]") {
  for (const auto& task : kPlanar) {
    INFO(task);
    const auto m = bcpo::test::mujoco_compile(task);
    bcpo::test::MjDataPtr d(mj_makeData(m.get()));
    Box2dWorld world(bcpo::envs::task_model(task), {});
    bcpo::Rng rng = bcpo::Rng::derive(9, "box2d-fk");
    std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(static_cast<std::size_t>(m->nv));
    for (auto& q : qpos)
      q += rng.uniform(-0.4, 0.4);
    for (auto& v : qvel)
      v = rng.uniform(-1.0, 1.0);
    std::copy(qpos.begin(), qpos.end(), d->qpos);
    std::copy(qvel.begin(), qvel.end(), d->qvel);
    mj_forward(m.get(), d.get());
    world.set_state(qpos, qvel);
    for (int b = 1; b < m->nbody; ++b) {
      INFO("body " << b);
      const auto pose = world.body_pose(b);
      mjtNum velocity[6];
      mj_objectVelocity(m.get(), d.get(), mjOBJ_BODY, b, velocity, 0);
      for (int k : {0, 2}) {
        CHECK(pose.origin[k] == Approx(d->xpos[3 * b + k]).margin(1e-5));
        CHECK(pose.com[k] == Approx(d->xipos[3 * b + k]).margin(1e-5));
        CHECK(pose.com_velocity[k] == Approx(velocity[3 + k]).margin(1e-4));
        for (int c : {0, 2})
          CHECK(pose.rotation[k][c] == Approx(d->xmat[9 * b + 3 * k + c]).margin(1e-5));
      }
      CHECK(pose.angular[1] == Approx(velocity[1]).margin(1e-4));
    }
  }
}

TEST_CASE("box2d: cartpole falls and swings as MuJoCo's", "[box2d]") {
  Box2dWorld world(bcpo::envs::task_model("cartpole"), {});
  const double mujoco_fall = bcpo::test::mujoco_fall_time(0.1);
  const double box2d_fall = bcpo::test::fall_time(world, 0.1);
  INFO("fall time: mujoco " << mujoco_fall << " s, box2d " << box2d_fall << " s");
  CHECK(box2d_fall == Approx(mujoco_fall).epsilon(0.05));
  Box2dWorld held(bcpo::test::held_cartpole(), {});
  const double mujoco_period = bcpo::test::mujoco_hanging_period();
  const double box2d_period = bcpo::test::hanging_period(held);
  INFO("period: mujoco " << mujoco_period << " s, box2d " << box2d_period << " s");
  CHECK(box2d_period == Approx(mujoco_period).epsilon(0.02));
}

TEST_CASE("box2d: joint dynamics follow MuJoCo's in free flight", "[box2d]") {
  // As for bullet (tests/support/engine_checks.hpp): the same torques for 0.2 s without gravity,
  // floor or limits. Walker2d's light legs flail chaotically under larger torques.
  const std::pair<const char*, double> cases[] = {
      {"hopper", 0.1}, {"walker2d", 0.01}, {"halfcheetah", 0.1}};
  for (const auto& [task, scale] : cases) {
    INFO(task);
    const auto flight = bcpo::test::free_flight(task, scale, [](const bcpo::envs::TaskModel& m) {
      return std::make_unique<Box2dWorld>(m, bcpo::box2d::WorldOptions{});
    });
    INFO("largest joint difference " << flight.error << " rad, largest motion " << flight.motion
                                     << " rad");
    WARN(task << " free flight: " << 100 * flight.error / flight.motion << " % of the motion");
    CHECK(flight.motion > 0.005);
    CHECK(flight.error < 0.06 * flight.motion);
  }
}

TEST_CASE("box2d: the walkers come to rest near MuJoCo's heights", "[box2d]") {
  // Reported in plugins/box2d/README.md. HalfCheetah stands on its legs: within 5 cm.
  for (const std::string task : {"hopper", "walker2d", "halfcheetah"}) {
    INFO(task);
    Box2dWorld world(bcpo::envs::task_model(task), {});
    const auto box2d = bcpo::test::rest(world, 5.0);
    const double mujoco = bcpo::test::mujoco_rest_height(task, 5.0);
    WARN(task << " rest height: mujoco " << mujoco << ", box2d " << box2d.height);
    if (task == "halfcheetah")
      CHECK(std::abs(box2d.height - mujoco) < 0.05);
    CHECK(box2d.speed < 0.1);
  }
}
#endif

TEST_CASE("box2d: each cartpole feature changes a fixed-action trajectory", "[box2d]") {
  Box2dEnv env = make("cartpole");
  bcpo::test::check_features_change_trajectory(env);
}

TEST_CASE("box2d: the same seed gives the same trajectories, another seed another reset",
          "[box2d]") {
  for (const std::string task : {"cartpole", "hopper", "walker2d"}) {
    INFO(task);
    Box2dEnv a = make(task), b = make(task);
    bcpo::test::check_seeding(a, b);
  }
}

TEST_CASE("box2d: rewards and termination follow the task rules on Box2D's state", "[box2d]") {
  Box2dEnv hopper = make("hopper");
  bcpo::test::check_hopper_rules(hopper);
  Box2dEnv cartpole = make("cartpole");
  bcpo::test::check_cartpole_rules(cartpole);
}

TEST_CASE("box2d: the step contract and bad input", "[box2d]") {
  Box2dEnv env = make("walker2d");
  auto wild = make_with("halfcheetah", "reset_noise_scale: 1e30\n");
  bcpo::test::check_step_contract(env, *wild, 1);
  CHECK_THAT(message_of<bcpo::ConfigError>([] { make_with("hopper", "velocity_iterations: 0\n"); }),
             Contains("test.yaml:2"));
  CHECK_THAT(
      message_of<bcpo::ConfigError>([] { make_with("hopper", "position_iterations: -3\n"); }),
      Contains("position_iterations"));
}

TEST_CASE("box2d: the plugin loads through the registry", "[box2d]") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto* record = registry.try_find(bcpo::PluginKind::env_backend, "box2d");
  REQUIRE(record != nullptr);
  CHECK_THAT(record->entry.description, Contains("halfcheetah"));
  bcpo::ConfigNode node = bcpo::parse_yaml("backend: box2d\ntask: walker2d\n", "env.yaml");
  auto env = registry.make_env(node);
  Eigen::VectorXf obs;
  env->reset(obs);
  CHECK(obs.size() == 17);
  bcpo::ConfigNode ant = bcpo::parse_yaml("backend: box2d\ntask: ant\n", "env.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_env(ant); }),
             Contains("env.yaml:2"));
}
