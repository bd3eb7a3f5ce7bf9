// The Bullet env: a BulletWorld per context, and the observation, reward, termination and reset
// of bcpo_envs' task rules on its generalized coordinates.
#include "bullet_env.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::bullet {

namespace {

using envs::ForwardFrom;
using envs::Task;

EnvInfo make_info(const envs::TaskSpec& spec, const envs::TaskParams& params) {
  if (params.max_steps < 1) {
    throw Error("bullet/" + spec.name + ": max_steps must be >= 1, got " +
                std::to_string(params.max_steps));
  }
  if (!(params.reset_noise_scale >= 0) || !std::isfinite(params.reset_noise_scale))
    throw Error("bullet/" + spec.name + ": reset_noise_scale must be a finite number >= 0");
  EnvInfo info;
  info.backend = "bullet";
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

const std::vector<std::string>& supported_tasks() {
  static const std::vector<std::string> tasks{"cartpole",    "hopper", "walker2d",
                                              "halfcheetah", "ant",    "humanoid"};
  return tasks;
}

BulletEnv::BulletEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
                     const WorldOptions& options, bool raw_physics)
    : spec_(spec),
      params_(params),
      options_(options),
      raw_(raw_physics),
      info_(make_info(spec, params)),
      defaults_(envs::task_model(spec.name)),
      pending_(info_.context_space.defaults()),
      active_(pending_),
      rng_(Rng::derive(0, "bullet-env")) {
  const auto& tasks = supported_tasks();
  if (std::find(tasks.begin(), tasks.end(), spec.name) == tasks.end())
    throw Error("bullet: task '" + spec.name + "' is not simulated by this backend");
  if (defaults_.actuators.size() != spec.act_dim)
    throw Error("bullet/" + spec.name + ": the model's actuators differ from the task's actions");
  if (options_.solver_iterations < 1)
    throw Error("bullet/" + spec.name + ": solver_iterations must be >= 1");
  if (!(options_.friction_cfm >= 0))
    throw Error("bullet/" + spec.name + ": friction_cfm must be >= 0");
  torso_ = defaults_.body_index("torso");
  qpos_.assign(static_cast<std::size_t>(defaults_.nq), 0.0);
  qvel_.assign(static_cast<std::size_t>(defaults_.nv), 0.0);
  ctrl_.assign(spec.act_dim, 0.0);
  rebuild(active_);
  context_applications_ = 0;  // the default world is not a context change
}

BulletEnv::~BulletEnv() = default;

void BulletEnv::rebuild(const Context& context) {
  world_.reset();
  world_ =
      std::make_unique<BulletWorld>(envs::model_with_context(defaults_, spec_, context), options_);
  mass_sum_ = world_->model().total_mass();
  ++context_applications_;
}

const Context& BulletEnv::context() const {
  return phase_ == Phase::running ? active_ : pending_;
}

void BulletEnv::seed(std::uint64_t seed) {
  rng_ = Rng::derive(seed, "bullet-env");
}

double BulletEnv::total_mass() const {
  const Context& c = context();
  if (&c == &active_)
    return mass_sum_;
  return envs::model_with_context(defaults_, spec_, c).total_mass();
}

void BulletEnv::reset(Eigen::VectorXf& observation) {
  phase_ = Phase::ended;  // until the reset succeeded
  if (!(pending_ == active_)) {
    rebuild(pending_);
    active_ = pending_;
  }
  envs::reset_state(spec_, params_, defaults_.qpos0, rng_, qpos_, qvel_);
  world_->set_state(qpos_, qvel_);
  world_->get_state(qpos_, qvel_);  // the free root's quaternion normalized, as Bullet holds it
  steps_ = 0;
  terms_ = {};
  terms_.healthy = healthy();
  phase_ = Phase::running;
  observation.resize(static_cast<Eigen::Index>(spec_.obs_dim));
  observe(observation);
}

void BulletEnv::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  world_->set_state(qpos, qvel);
  world_->get_state(qpos_, qvel_);
}

bool BulletEnv::healthy() const {
  return envs::is_healthy(spec_, qpos_, qvel_);
}

double BulletEnv::forward_position() const {
  switch (spec_.forward_from) {
    case ForwardFrom::none:
      return 0.0;
    case ForwardFrom::root_slide:
      return qpos_[0];
    case ForwardFrom::torso_position:
      return world_->body_pose(torso_).origin[0];
    case ForwardFrom::center_of_mass: {
      const auto& bodies = world_->model().bodies;
      double x = 0.0;
      for (std::size_t b = 1; b < bodies.size(); ++b)
        x += bodies[b].mass * world_->body_pose(static_cast<int>(b)).com[0];
      return x / mass_sum_;
    }
  }
  return 0.0;
}

void BulletEnv::observe(Eigen::VectorXf& observation) const {
  float* out = observation.data();
  out += envs::observe_joint_state(spec_, qpos_, qvel_, out);
  if (spec_.task != Task::humanoid)
    return;
  // MuJoCo's com-based quantities, about the centre of mass of the whole tree (subtree_com of
  // the root body), for every body including the world.
  const auto& bodies = world_->model().bodies;
  const std::size_t nbody = bodies.size();
  double cx = 0, cy = 0, cz = 0;
  for (std::size_t b = 1; b < nbody; ++b) {
    const auto p = world_->body_pose(static_cast<int>(b)).com;
    cx += bodies[b].mass * p[0];
    cy += bodies[b].mass * p[1];
    cz += bodies[b].mass * p[2];
  }
  const envs::Vec3 c{cx / mass_sum_, cy / mass_sum_, cz / mass_sum_};
  const auto cross = [](const envs::Vec3& a, const envs::Vec3& b) {
    return envs::Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                      a[0] * b[1] - a[1] * b[0]};
  };
  // cinert: (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) about c in world axes, mass * (com - c), mass.
  for (std::size_t b = 0; b < nbody; ++b) {
    if (b == 0) {
      for (int k = 0; k < 10; ++k)
        *out++ = 0.0f;
      continue;
    }
    const BodyPose pose = world_->body_pose(static_cast<int>(b));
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
    const envs::Vec3 d{pose.com[0] - c[0], pose.com[1] - c[1], pose.com[2] - c[2]};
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
    const BodyPose pose = world_->body_pose(static_cast<int>(b));
    const envs::Vec3 arm{c[0] - pose.com[0], c[1] - pose.com[1], c[2] - pose.com[2]};
    const envs::Vec3 spin = cross(pose.angular, arm);
    for (int k = 0; k < 3; ++k)
      *out++ = static_cast<float>(pose.angular[static_cast<std::size_t>(k)]);
    for (std::size_t k = 0; k < 3; ++k)
      *out++ = static_cast<float>(pose.com_velocity[k] + spin[k]);
  }
  for (double f : world_->actuator_forces())
    *out++ = static_cast<float>(f);
  // cfrc_ext: contact wrench (torque about c, force) on each body; the world gets the reactions.
  envs::Vec3 world_torque{0, 0, 0}, world_force{0, 0, 0};
  float* world_slot = out;
  out += 6;
  for (std::size_t b = 1; b < nbody; ++b) {
    const BodyPose pose = world_->body_pose(static_cast<int>(b));
    const auto [torque_com, force] = world_->contact_wrench(static_cast<int>(b));
    const envs::Vec3 arm{pose.com[0] - c[0], pose.com[1] - c[1], pose.com[2] - c[2]};
    const envs::Vec3 shift = cross(arm, force);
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

void BulletEnv::fail_step(const std::string& what) {
  phase_ = Phase::ended;
  last_terminated_ = true;
  throw Error("bullet/" + spec_.name + ": " + what);
}

void BulletEnv::check_instability() {
  const auto bad = [](double x) { return !std::isfinite(x) || std::abs(x) > kHuge; };
  for (std::size_t i = 0; i < qpos_.size() + qvel_.size(); ++i) {
    const bool is_pos = i < qpos_.size();
    const double x = is_pos ? qpos_[i] : qvel_[i - qpos_.size()];
    if (bad(x)) {
      fail_step(
          "the simulation became unstable at step " + std::to_string(steps_ + 1) + " (" +
          (is_pos ? "qpos[" + std::to_string(i) : "qvel[" + std::to_string(i - qpos_.size())) +
          "] = " + std::to_string(x) + "; context " + info_.context_space.format(active_) + ")");
    }
  }
}

void BulletEnv::step(std::span<const float> action, StepResult& result) {
  if (phase_ != Phase::running) {
    const std::string where = "bullet/" + spec_.name + ": step() ";
    if (phase_ == Phase::before_first_reset)
      throw Error(where + "before the first reset()");
    throw Error(where + "after the episode ended (" +
                (last_terminated_ ? "terminated" : "truncated") + " at step " +
                std::to_string(steps_) + "); call reset() first");
  }
  if (action.size() != spec_.act_dim) {
    throw Error("bullet/" + spec_.name + ": action has " + std::to_string(action.size()) +
                " values, the action space has " + std::to_string(spec_.act_dim));
  }
  const double sum_sq = envs::clip_action(spec_, "bullet", action, ctrl_);
  const double x_before = raw_ ? 0.0 : forward_position();
  for (int k = 0; k < spec_.frame_skip; ++k)
    world_->step(ctrl_);
  world_->get_state(qpos_, qvel_);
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
  terms_ = envs::reward_terms(spec_, params_, x_before, forward_position(), sum_sq, is_healthy);
  result.reward = envs::step_reward(spec_, terms_);
  result.terminated = envs::step_terminates(spec_, params_, is_healthy);
  result.truncated = steps_ >= info_.max_steps;
  result.observation.resize(static_cast<Eigen::Index>(spec_.obs_dim));
  observe(result.observation);
  if (result.done()) {
    phase_ = Phase::ended;
    last_terminated_ = result.terminated;
  }
}

ConfigSchema config_schema() {
  ConfigSchema schema;
  const ConfigSchema shared = envs::task_config_schema();
  for (const ParamSpec& p : shared.params()) {
    ParamSpec& mine = schema.optional(p.key, p.type, p.description);
    mine = p;
    if (p.key == "task")
      mine.choices = supported_tasks();
  }
  schema
      .integer("solver_iterations", 50,
               "iterations of Bullet's constraint solver (contacts, joint limits) per physics "
               "step")
      .at_least(1)
      .at_most(10000);
  schema
      .number("friction_cfm", 1e-2,
              "constraint force mixing of friction: > 0 lets friction creep under a lasting "
              "load as MuJoCo's soft friction does (0: Bullet's rigid friction)")
      .at_least(0)
      .at_most(10);
  schema.boolean("raw_physics", false,
                 "benchmarking only: step() runs plain physics steps (torques and "
                 "stepSimulation) with no observation, reward or termination (bcpo bench env)");
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const envs::TaskSpec& spec = envs::read_task(cfg);
  const auto& tasks = supported_tasks();
  if (std::find(tasks.begin(), tasks.end(), spec.name) == tasks.end()) {
    std::string list;
    for (const auto& t : tasks)
      list += (list.empty() ? "" : ", ") + t;
    cfg.fail("task",
             "the bullet backend does not simulate '" + spec.name + "'; it simulates: " + list);
  }
  const envs::TaskParams params = envs::read_task_params(spec, cfg);
  WorldOptions options;
  if (cfg.has("solver_iterations")) {
    const auto n = cfg.integer("solver_iterations");
    if (n < 1 || n > 10000)
      cfg.fail("solver_iterations", "must be an integer in [1, 10000], got " + std::to_string(n));
    options.solver_iterations = static_cast<int>(n);
  }
  if (cfg.has("friction_cfm")) {
    const double v = cfg.number("friction_cfm");
    if (!(v >= 0 && v <= 10))
      cfg.fail("friction_cfm", "must be a number in [0, 10]");
    options.friction_cfm = v;
  }
  const bool raw = cfg.has("raw_physics") && cfg.boolean("raw_physics");
  return std::make_unique<BulletEnv>(spec, params, options, raw);
}

}  // namespace bcpo::bullet
