#pragma once
// Physical quantities every engine backend must share with MuJoCo, measured the same way on any
// envs::TaskPhysics and on MuJoCo's own compilation of the model (tests of the bullet and box2d
// backends). Include where the test links MuJoCo and defines BCPO_TEST_WITH_MUJOCO.
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <vector>

#include <catch2/catch.hpp>

#include "bcpo/envs/coordinate_env.hpp"
#include "bcpo/envs/task_model.hpp"
#include "mujoco_reference.hpp"

namespace bcpo::test {

inline constexpr double kTwelveDegrees = 12.0 * std::numbers::pi / 180.0;

// Seconds until CartPole's |theta| reaches 12 degrees from theta0 under zero force.
inline double fall_time(envs::TaskPhysics& physics, double theta0) {
  std::vector<double> qpos{0.0, theta0}, qvel{0.0, 0.0}, ctrl{0.0};
  physics.set_state(qpos, qvel);
  for (int i = 1; i < 100000; ++i) {
    physics.step(ctrl);
    physics.get_state(qpos, qvel);
    if (std::abs(qpos[1]) >= kTwelveDegrees)
      return i * physics.model().timestep;
  }
  return -1;
}

inline double mujoco_fall_time(double theta0) {
  const auto m = mujoco_compile("cartpole");
  MjDataPtr d(mj_makeData(m.get()));
  d->qpos[1] = theta0;
  for (int i = 1; i < 100000; ++i) {
    mj_step(m.get(), d.get());
    if (std::abs(d->qpos[1]) >= kTwelveDegrees)
      return i * m->opt.timestep;
  }
  return -1;
}

// The mean period of oscillation about `centre`, from upward zero crossings of (angle - centre)
// over `seconds`; `sample()` advances one step of `dt` and returns the angle.
inline double period(const std::function<double()>& sample, double centre, double dt,
                     double seconds) {
  std::vector<double> crossings;
  double previous = sample() - centre;
  for (int i = 1; i * dt < seconds; ++i) {
    const double now = sample() - centre;
    if (previous < 0 && now >= 0)
      crossings.push_back((i - now / (now - previous)) * dt);  // interpolated
    previous = now;
  }
  REQUIRE(crossings.size() >= 3);
  return (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

// CartPole's model with the cart held in place (an immovable cart), for the hanging pole.
inline envs::TaskModel held_cartpole() {
  envs::TaskModel m = envs::task_model("cartpole");
  m.bodies[static_cast<std::size_t>(m.body_index("cart"))].mass = 1e9;
  return m;
}

// The hanging pole's small-oscillation period from pi + 0.05 rad.
inline double hanging_period(envs::TaskPhysics& held) {
  const double pi = std::numbers::pi;
  std::vector<double> qpos{0.0, pi + 0.05}, qvel{0.0, 0.0}, ctrl{0.0};
  held.set_state(qpos, qvel);
  return period(
      [&] {
        held.step(ctrl);
        held.get_state(qpos, qvel);
        return qpos[1];
      },
      pi, held.model().timestep, 10.0);
}

inline double mujoco_hanging_period() {
  const double pi = std::numbers::pi;
  const auto m = mujoco_compile("cartpole");
  MjDataPtr d(mj_makeData(m.get()));
  m->body_mass[mj_name2id(m.get(), mjOBJ_BODY, "cart")] = 1e9;
  mj_setConst(m.get(), d.get());
  d->qpos[1] = pi + 0.05;
  return period(
      [&] {
        mj_step(m.get(), d.get());
        return d->qpos[1];
      },
      pi, m->opt.timestep, 10.0);
}

// Torso height after `seconds` of zero action from qpos0 (planar qpos[1], free roots qpos[2]),
// and the largest speed then.
struct Rest {
  double height = 0;
  double speed = 0;
};
inline std::size_t height_index(const envs::TaskModel& m) {
  return m.joints[0].type == envs::JointType::free ? 2 : 1;
}
inline Rest rest(envs::TaskPhysics& physics, double seconds) {
  const auto& m = physics.model();
  std::vector<double> ctrl(m.actuators.size(), 0.0);
  std::vector<double> qpos(static_cast<std::size_t>(m.nq)), qvel(static_cast<std::size_t>(m.nv));
  for (int i = 0; i * m.timestep < seconds; ++i)
    physics.step(ctrl);
  physics.get_state(qpos, qvel);
  Rest r{qpos[height_index(m)], 0.0};
  for (double v : qvel)
    r.speed = std::max(r.speed, std::abs(v));
  return r;
}
inline double mujoco_rest_height(std::string_view task, double seconds) {
  const auto m = mujoco_compile(task);
  MjDataPtr d(mj_makeData(m.get()));
  for (int i = 0; i * m->opt.timestep < seconds; ++i)
    mj_step(m.get(), d.get());
  return d->qpos[height_index(envs::task_model(task))];
}

// Free flight: no gravity, the floor far away and joint limits off; the same torques
// (scale * sin(1 + 2.3 a) for actuator a) for 0.2 s on MuJoCo and on the engine. The largest
// difference of a joint coordinate (the root's excluded) and the largest joint motion on MuJoCo.
struct FreeFlight {
  double error = 0;
  double motion = 0;
};
inline FreeFlight free_flight(std::string_view task, double scale,
                              const envs::PhysicsFactory& make) {
  const auto m = mujoco_compile(task);
  m->opt.gravity[2] = 0;
  m->geom_pos[2] = -100;  // the floor (geom 0)
  for (int j = 0; j < m->njnt; ++j)
    m->jnt_limited[j] = 0;
  envs::TaskModel model = envs::task_model(task);
  model.gravity = {0, 0, 0};
  model.geoms[0].pos[2] = -100;
  for (auto& j : model.joints)
    j.range.reset();
  MjDataPtr d(mj_makeData(m.get()));
  const auto physics = make(model);
  std::vector<double> ctrl(static_cast<std::size_t>(m->nu));
  for (int a = 0; a < m->nu; ++a)
    d->ctrl[a] = ctrl[static_cast<std::size_t>(a)] = scale * std::sin(1.0 + 2.3 * a);
  for (int i = 0; i * m->opt.timestep < 0.2; ++i) {
    mj_step(m.get(), d.get());
    physics->step(ctrl);
  }
  std::vector<double> qpos(static_cast<std::size_t>(m->nq)), qvel(static_cast<std::size_t>(m->nv));
  physics->get_state(qpos, qvel);
  const int first = model.joints[0].type == envs::JointType::free ? 7 : 3;
  FreeFlight f;
  for (int i = first; i < m->nq; ++i) {
    f.error = std::max(f.error, std::abs(qpos[static_cast<std::size_t>(i)] - d->qpos[i]));
    f.motion = std::max(f.motion, std::abs(d->qpos[i] - m->qpos0[i]));
  }
  return f;
}

}  // namespace bcpo::test
