// CoordinateEnv: a TaskPhysics per context, and the observation, reward, termination and reset
// of the task rules on its generalized coordinates.
#include "bcpo/envs/coordinate_env.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "bcpo/error.hpp"

namespace bcpo::envs {

namespace {

EnvInfo make_info(const std::string& backend, const TaskSpec& spec, const TaskParams& params) {
  if (params.max_steps < 1) {
    throw Error(backend + "/" + spec.name + ": max_steps must be >= 1, got " +
                std::to_string(params.max_steps));
  }
  if (!(params.reset_noise_scale >= 0) || !std::isfinite(params.reset_noise_scale))
    throw Error(backend + "/" + spec.name + ": reset_noise_scale must be a finite number >= 0");
  EnvInfo info;
  info.backend = backend;
  info.task = spec.name;
  info.observation_space = BoxSpace::unbounded(spec.obs_dim);
  info.action_space = BoxSpace::uniform_bounds(spec.act_dim, spec.act_low, spec.act_high);
  info.context_space = spec.context_space();
  info.dt = spec.dt();
  info.frame_skip = spec.frame_skip;
  info.max_steps = params.max_steps;
  return info;
}

// MuJoCo's mjMAXVAL: a state beyond it is a diverged simulation.
constexpr double kHuge = 1e10;

}  // namespace

std::string TaskPhysics::divergence(std::span<const double> qpos,
                                    std::span<const double> qvel) const {
  const auto bad = [](double x) { return !std::isfinite(x) || std::abs(x) > kHuge; };
  for (std::size_t i = 0; i < qpos.size(); ++i) {
    if (bad(qpos[i]))
      return "qpos[" + std::to_string(i) + "] = " + std::to_string(qpos[i]);
  }
  for (std::size_t i = 0; i < qvel.size(); ++i) {
    if (bad(qvel[i]))
      return "qvel[" + std::to_string(i) + "] = " + std::to_string(qvel[i]);
  }
  return {};
}

double TaskPhysics::mass_moment_x() const {
  const auto& bodies = model().bodies;
  double x = 0.0;
  for (std::size_t b = 1; b < bodies.size(); ++b)
    x += bodies[b].mass * body_pose(static_cast<int>(b)).com[0];
  return x;
}

CoordinateEnv::CoordinateEnv(std::string backend, const TaskSpec& spec, const TaskParams& params,
                             PhysicsFactory factory, bool raw_physics)
    : backend_(std::move(backend)),
      spec_(spec),
      params_(params),
      factory_(std::move(factory)),
      raw_(raw_physics),
      info_(make_info(backend_, spec, params)),
      defaults_(task_model(spec.name)),
      pending_(info_.context_space.defaults()),
      active_(pending_),
      // A fixed stream until seed() is called, so even an unseeded env is reproducible.
      rng_(Rng::derive(0, (backend_ + "-env").c_str())) {
  if (defaults_.actuators.size() != spec.act_dim) {
    throw Error(backend_ + "/" + spec.name +
                ": the model's actuators differ from the task's actions");
  }
  torso_ = defaults_.body_index("torso");
  qpos_.assign(static_cast<std::size_t>(defaults_.nq), 0.0);
  qvel_.assign(static_cast<std::size_t>(defaults_.nv), 0.0);
  ctrl_.assign(spec.act_dim, 0.0);
  rebuild(active_);
  context_applications_ = 0;  // the default world is not a context change
}

CoordinateEnv::~CoordinateEnv() = default;

void CoordinateEnv::rebuild(const Context& context) {
  physics_current_ = false;  // until the change succeeded: a failed one is retried at reset
  if (!physics_ || !physics_->set_context(context)) {
    physics_.reset();  // the old engine goes before the new one is built
    physics_ = factory_(model_with_context(defaults_, spec_, context));
  }
  mass_sum_ = physics_->model().total_mass();
  ++context_applications_;
  physics_current_ = true;
}

const Context& CoordinateEnv::context() const {
  return phase_ == Phase::running ? active_ : pending_;
}

void CoordinateEnv::seed(std::uint64_t seed) {
  rng_ = Rng::derive(seed, (backend_ + "-env").c_str());
}

double CoordinateEnv::total_mass() const {
  const Context& c = context();
  if (&c == &active_)
    return mass_sum_;
  return model_with_context(defaults_, spec_, c).total_mass();
}

void CoordinateEnv::reset(Eigen::VectorXf& observation) {
  phase_ = Phase::ended;  // until the reset succeeded
  if (!physics_current_ || !(pending_ == active_)) {
    rebuild(pending_);
    active_ = pending_;
  }
  // The engine's qpos0 (MuJoCo's compiled one may differ from the reader's in the last digit).
  reset_state(spec_, params_, physics_->model().qpos0, rng_, qpos_, qvel_);
  physics_->reset(qpos_, qvel_);
  physics_->get_state(qpos_, qvel_);  // as the engine holds it (a free root's unit quaternion)
  steps_ = 0;
  terms_ = {};
  terms_.healthy = healthy();
  phase_ = Phase::running;
  observation.resize(static_cast<Eigen::Index>(spec_.obs_dim));
  observe(observation);
}

void CoordinateEnv::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  if (qpos.size() != qpos_.size() || qvel.size() != qvel_.size()) {
    throw Error(backend_ + "/" + spec_.name + ": set_state needs " + std::to_string(qpos_.size()) +
                " qpos and " + std::to_string(qvel_.size()) + " qvel values");
  }
  physics_->set_state(qpos, qvel);
  physics_->get_state(qpos_, qvel_);
}

bool CoordinateEnv::healthy() const {
  return is_healthy(spec_, qpos_, qvel_);
}

double CoordinateEnv::forward_position() const {
  switch (spec_.forward_from) {
    case ForwardFrom::none:
      return 0.0;
    case ForwardFrom::root_slide:
      return qpos_[0];
    case ForwardFrom::torso_position:
      return physics_->body_pose(torso_).origin[0];
    case ForwardFrom::center_of_mass:
      return physics_->mass_moment_x() / mass_sum_;
  }
  return 0.0;
}

void CoordinateEnv::observe(Eigen::VectorXf& observation) const {
  float* out = observation.data();
  out += observe_joint_state(spec_, qpos_, qvel_, out);
  if (spec_.task == Task::humanoid && !physics_->observe_com_blocks(out))
    observe_humanoid_blocks(out);
}

void CoordinateEnv::observe_humanoid_blocks(float* out) const {
  // MuJoCo's com-based quantities, about the centre of mass of the whole tree (subtree_com of
  // the root body), for every body including the world.
  const auto& bodies = physics_->model().bodies;
  const std::size_t nbody = bodies.size();
  // Each body's pose once per observation (the blocks below read it four times).
  poses_.resize(nbody);  // allocates only on the first observation
  for (std::size_t b = 1; b < nbody; ++b)
    poses_[b] = physics_->body_pose(static_cast<int>(b));
  double cx = 0, cy = 0, cz = 0;
  for (std::size_t b = 1; b < nbody; ++b) {
    const auto& p = poses_[b].com;
    cx += bodies[b].mass * p[0];
    cy += bodies[b].mass * p[1];
    cz += bodies[b].mass * p[2];
  }
  const Vec3 c{cx / mass_sum_, cy / mass_sum_, cz / mass_sum_};
  const auto cross = [](const Vec3& a, const Vec3& b) {
    return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  // cinert: (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) about c in world axes, mass * (com - c), mass.
  for (std::size_t b = 0; b < nbody; ++b) {
    if (b == 0) {
      for (int k = 0; k < 10; ++k)
        *out++ = 0.0f;
      continue;
    }
    const BodyPose& pose = poses_[b];
    const double m = bodies[b].mass;
    const auto& r = pose.rotation;
    const auto& local = bodies[b].inertia;
    double inertia[3][3];
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double v = 0;
        for (int k = 0; k < 3; ++k)
          for (int l = 0; l < 3; ++l)
            v += r[i][k] * local[k][l] * r[j][l];
        inertia[i][j] = v;
      }
    }
    const Vec3 d{pose.com[0] - c[0], pose.com[1] - c[1], pose.com[2] - c[2]};
    const double xx = inertia[0][0] + m * (d[1] * d[1] + d[2] * d[2]);
    const double yy = inertia[1][1] + m * (d[0] * d[0] + d[2] * d[2]);
    const double zz = inertia[2][2] + m * (d[0] * d[0] + d[1] * d[1]);
    const double xy = inertia[0][1] - m * d[0] * d[1];
    const double xz = inertia[0][2] - m * d[0] * d[2];
    const double yz = inertia[1][2] - m * d[1] * d[2];
    for (double v : {xx, yy, zz, xy, xz, yz, m * d[0], m * d[1], m * d[2], m})
      *out++ = static_cast<float>(v);
  }
  // cvel: angular velocity, and the linear velocity of the body's point at c.
  for (std::size_t b = 0; b < nbody; ++b) {
    if (b == 0) {
      for (int k = 0; k < 6; ++k)
        *out++ = 0.0f;
      continue;
    }
    const BodyPose& pose = poses_[b];
    const Vec3 arm{c[0] - pose.com[0], c[1] - pose.com[1], c[2] - pose.com[2]};
    const Vec3 spin = cross(pose.angular, arm);
    for (int k = 0; k < 3; ++k)
      *out++ = static_cast<float>(pose.angular[static_cast<std::size_t>(k)]);
    for (std::size_t k = 0; k < 3; ++k)
      *out++ = static_cast<float>(pose.com_velocity[k] + spin[k]);
  }
  for (double f : physics_->actuator_forces())
    *out++ = static_cast<float>(f);
  // cfrc_ext: contact wrench (torque about c, force) on each body; the world gets the reactions.
  Vec3 world_torque{0, 0, 0}, world_force{0, 0, 0};
  float* world_slot = out;
  out += 6;
  for (std::size_t b = 1; b < nbody; ++b) {
    const BodyPose& pose = poses_[b];
    const auto [torque_com, force] = physics_->contact_wrench(static_cast<int>(b));
    const Vec3 arm{pose.com[0] - c[0], pose.com[1] - c[1], pose.com[2] - c[2]};
    const Vec3 shift = cross(arm, force);
    for (std::size_t k = 0; k < 3; ++k) {
      const double t = torque_com[k] + shift[k];
      *out++ = static_cast<float>(t);
      world_torque[k] -= t;
      world_force[k] -= force[k];
    }
    for (std::size_t k = 0; k < 3; ++k)
      *out++ = static_cast<float>(force[k]);
  }
  for (std::size_t k = 0; k < 3; ++k) {
    world_slot[k] = static_cast<float>(world_torque[k]);
    world_slot[3 + k] = static_cast<float>(world_force[k]);
  }
}

void CoordinateEnv::fail_step(const std::string& what) {
  phase_ = Phase::ended;
  last_terminated_ = true;
  throw Error(backend_ + "/" + spec_.name + ": " + what);
}

void CoordinateEnv::check_instability() {
  const std::string why = physics_->divergence(qpos_, qvel_);
  if (!why.empty()) {
    fail_step("the simulation became unstable at step " + std::to_string(steps_ + 1) + " (" + why +
              "; context " + info_.context_space.format(active_) + ")");
  }
}

void CoordinateEnv::step(std::span<const float> action, StepResult& result) {
  if (phase_ != Phase::running) {
    const std::string where = backend_ + "/" + spec_.name + ": step() ";
    if (phase_ == Phase::before_first_reset)
      throw Error(where + "before the first reset()");
    throw Error(where + "after the episode ended (" +
                (last_terminated_ ? "terminated" : "truncated") + " at step " +
                std::to_string(steps_) + "); call reset() first");
  }
  if (action.size() != spec_.act_dim) {
    throw Error(backend_ + "/" + spec_.name + ": action has " + std::to_string(action.size()) +
                " values, the action space has " + std::to_string(spec_.act_dim));
  }
  const double sum_sq = clip_action(spec_, backend_, action, ctrl_);
  const double x_before = raw_ ? 0.0 : forward_position();
  try {
    for (int k = 0; k < spec_.frame_skip; ++k)
      physics_->step(ctrl_);
  } catch (...) {
    // An engine error (MuJoCo's mju_error) may leave its state half-updated: the episode is over
    // (raw mode leaves the last episode's ending in later messages, as MuJoCo's env did).
    phase_ = Phase::ended;
    if (!raw_)
      last_terminated_ = true;
    throw;
  }
  physics_->get_state(qpos_, qvel_);
  if (raw_) {
    ++steps_;
    result.reward = 0.0;
    result.terminated = false;
    result.truncated = steps_ >= info_.max_steps;
    if (result.truncated) {
      phase_ = Phase::ended;
      last_terminated_ = false;
    }
    return;
  }
  check_instability();
  ++steps_;
  const bool is_healthy = healthy();
  terms_ = reward_terms(spec_, params_, x_before, forward_position(), sum_sq, is_healthy);
  result.reward = step_reward(spec_, terms_);
  result.terminated = step_terminates(spec_, params_, is_healthy);
  result.truncated = steps_ >= info_.max_steps;
  result.observation.resize(static_cast<Eigen::Index>(spec_.obs_dim));
  observe(result.observation);
  if (result.done()) {
    phase_ = Phase::ended;
    last_terminated_ = result.terminated;
  }
}

}  // namespace bcpo::envs
