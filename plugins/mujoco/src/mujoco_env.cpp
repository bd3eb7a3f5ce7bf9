// The MuJoCo env: one compiled model per Env, the context applied to it at reset, and the
// observation, reward and termination of bcpo_envs' task specs.
#include "mujoco_env.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "bcpo/error.hpp"

namespace bcpo::mujoco {

namespace {

using envs::ForwardFrom;
using envs::Task;

EnvInfo make_info(const envs::TaskSpec& spec, const envs::TaskParams& params) {
  if (params.max_steps < 1) {
    throw Error("mujoco/" + spec.name + ": max_steps must be >= 1, got " +
                std::to_string(params.max_steps));
  }
  if (!(params.reset_noise_scale >= 0) || !std::isfinite(params.reset_noise_scale)) {
    throw Error("mujoco/" + spec.name + ": reset_noise_scale must be a finite number >= 0");
  }
  EnvInfo info;
  info.backend = "mujoco";
  info.task = spec.name;
  // Unbounded: velocities, and the last observation of an episode, have no useful bound.
  info.observation_space = BoxSpace::unbounded(spec.obs_dim);
  info.action_space = BoxSpace::uniform_bounds(spec.act_dim, spec.act_low, spec.act_high);
  info.context_space = spec.context_space();
  info.dt = spec.dt();
  info.frame_skip = spec.frame_skip;
  info.max_steps = params.max_steps;
  return info;
}

bool close(double a, double b, double tolerance = 1e-9) {
  return std::abs(a - b) <= tolerance * std::max(1.0, std::abs(b));
}

// Rod of half-length l and radius r about its centre of mass.
std::array<double, 3> rod_inertia(double mass, double half_length, double radius) {
  const double across = mass * (2 * half_length) * (2 * half_length) / 12.0;
  return {across, across, mass * radius * radius / 2.0};
}

}  // namespace

MujocoEnv::MujocoEnv(const envs::TaskSpec& spec, const envs::TaskParams& params, bool raw_physics)
    : spec_(spec),
      params_(params),
      raw_(raw_physics),
      info_(make_info(spec, params)),
      m_(load_task_model(spec.name)),
      pending_(info_.context_space.defaults()),
      active_(pending_),
      // A fixed stream until seed() is called, so even an unseeded env is reproducible.
      rng_(Rng::derive(0, "mujoco-env")) {
  d_.reset(mj_makeData(m_.get()));
  if (!d_)
    throw Error("mujoco/" + spec_.name + ": mj_makeData failed");
  const mjModel* m = m_.get();
  default_mass_.assign(m->body_mass, m->body_mass + m->nbody);
  default_inertia_.assign(m->body_inertia, m->body_inertia + 3 * m->nbody);
  default_ipos_.assign(m->body_ipos, m->body_ipos + 3 * m->nbody);
  default_geom_size_.assign(m->geom_size, m->geom_size + 3 * m->ngeom);
  default_geom_pos_.assign(m->geom_pos, m->geom_pos + 3 * m->ngeom);
  default_geom_rbound_.assign(m->geom_rbound, m->geom_rbound + m->ngeom);
  default_total_mass_ = 0.0;
  for (double x : default_mass_)
    default_total_mass_ += x;
  torso_ = mj_name2id(m, mjOBJ_BODY, "torso");
  cart_ = mj_name2id(m, mjOBJ_BODY, "cart");
  pole_ = mj_name2id(m, mjOBJ_BODY, "pole");
  pole_geom_ = mj_name2id(m, mjOBJ_GEOM, "pole_geom");
  check_model();
  // The compiled model is the default context's physics.
  physics_matches_active_ = true;
  mass_sum_ = default_total_mass_;
  mj_forward(m, d_.get());
}

MujocoEnv::~MujocoEnv() = default;

// The plugin's code indexes qpos, qvel and the bodies by the task spec: the model must agree.
void MujocoEnv::check_model() const {
  const mjModel* m = m_.get();
  const std::string where = "mujoco/" + spec_.name + ": embedded model ";
  if (m->nu != static_cast<int>(spec_.act_dim)) {
    throw Error(where + "has " + std::to_string(m->nu) + " actuators, the task " +
                std::to_string(spec_.act_dim));
  }
  for (int i = 0; i < m->nu; ++i) {
    if (!m->actuator_ctrllimited[i] ||  // The action bounds are float32.
        !close(m->actuator_ctrlrange[2 * i], spec_.act_low, 1e-6) ||
        !close(m->actuator_ctrlrange[2 * i + 1], spec_.act_high, 1e-6)) {
      throw Error(where + "actuator " + std::to_string(i) + " has another control range than " +
                  "the task's action space");
    }
  }
  if (!close(m->opt.timestep, spec_.timestep)) {
    throw Error(where + "has timestep " + std::to_string(m->opt.timestep) + ", the task " +
                std::to_string(spec_.timestep));
  }
  std::size_t obs = 0;
  switch (spec_.task) {
    case Task::cartpole:
      obs = 4;
      if (m->nq != 2 || m->nv != 2 || cart_ < 0 || pole_ < 0 || pole_geom_ < 0 ||
          m->geom_type[pole_geom_] != mjGEOM_CAPSULE) {
        throw Error(where + "lacks the slider, hinge, cart, pole or capsule pole_geom");
      }
      {
        const auto& f = spec_.context_features;
        const double pm = f[envs::kPoleMass].default_value;
        const double l = f[envs::kPoleLength].default_value;
        const double r = m->geom_size[3 * pole_geom_];
        const auto inertia = rod_inertia(pm, l, r);
        bool ok = close(m->body_mass[pole_], pm) &&
                  close(m->body_mass[cart_], f[envs::kCartMass].default_value) &&
                  close(m->body_ipos[3 * pole_ + 2], l) &&
                  close(m->geom_size[3 * pole_geom_ + 1], l) &&
                  close(m->geom_pos[3 * pole_geom_ + 2], l);
        for (int k = 0; k < 3; ++k)
          ok = ok && close(m->body_inertia[3 * pole_ + k], inertia[k]);
        if (!ok) {
          throw Error(where +
                      "does not have the default pole_mass, pole_length, cart_mass and "
                      "rod inertia of the context");
        }
      }
      break;
    case Task::hopper:
    case Task::walker2d:
    case Task::halfcheetah:
      obs = (m->nq - 1) + m->nv;
      break;
    case Task::ant:
      obs = (m->nq - 2) + m->nv;
      if (torso_ < 0)
        throw Error(where + "has no body named torso");
      break;
    case Task::humanoid:
      obs = (m->nq - 2) + m->nv + 10 * m->nbody + 6 * m->nbody + m->nv + 6 * m->nbody;
      break;
  }
  if (obs != spec_.obs_dim) {
    throw Error(where + "gives " + std::to_string(obs) + " observations, the task " +
                std::to_string(spec_.obs_dim));
  }
}

const Context& MujocoEnv::context() const {
  return phase_ == Phase::running ? active_ : pending_;
}

void MujocoEnv::seed(std::uint64_t seed) {
  rng_ = Rng::derive(seed, "mujoco-env");
}

double MujocoEnv::total_mass() const {
  const Context& c = context();
  if (spec_.task == Task::cartpole) {
    return default_total_mass_ - default_mass_[cart_] - default_mass_[pole_] +
           c.values[envs::kCartMass] + c.values[envs::kPoleMass];
  }
  return c.values[envs::kKappa] * default_total_mass_;
}

// Writes the context into the model from the stored defaults (never from the current values, so
// contexts do not compound), then recomputes the constants MuJoCo derives from masses and
// inertias at compile time (body_subtreemass, dof/body/tendon invweight0, actuator_acc0,
// stat.meaninertia, ...) with mj_setConst, as a recompiled model would have them.
void MujocoEnv::apply_physics(const Context& context) {
  mjModel* m = m_.get();
  if (spec_.task == Task::cartpole) {
    const auto& f = spec_.context_features;
    const double pm = context.values[envs::kPoleMass];
    const double l = context.values[envs::kPoleLength];
    const double cm = context.values[envs::kCartMass];
    const double l_ratio = l / f[envs::kPoleLength].default_value;
    // Restore every body, then change the two of the context.
    std::copy(default_mass_.begin(), default_mass_.end(), m->body_mass);
    std::copy(default_inertia_.begin(), default_inertia_.end(), m->body_inertia);
    std::copy(default_ipos_.begin(), default_ipos_.end(), m->body_ipos);
    std::copy(default_geom_size_.begin(), default_geom_size_.end(), m->geom_size);
    std::copy(default_geom_pos_.begin(), default_geom_pos_.end(), m->geom_pos);
    std::copy(default_geom_rbound_.begin(), default_geom_rbound_.end(), m->geom_rbound);
    // The cart: its mass, and its inertia in proportion.
    m->body_mass[cart_] = cm;
    const double cart_ratio = cm / default_mass_[cart_];
    for (int k = 0; k < 3; ++k)
      m->body_inertia[3 * cart_ + k] = default_inertia_[3 * cart_ + k] * cart_ratio;
    // The pole: a rod of half-length l hinged at one end, centre of mass at l.
    const double r = default_geom_size_[3 * pole_geom_];
    m->body_mass[pole_] = pm;
    for (int k = 0; k < 3; ++k)
      m->body_ipos[3 * pole_ + k] = default_ipos_[3 * pole_ + k] * l_ratio;
    const auto inertia = rod_inertia(pm, l, r);
    for (int k = 0; k < 3; ++k)
      m->body_inertia[3 * pole_ + k] = inertia[k];
    m->geom_size[3 * pole_geom_ + 1] = l;
    for (int k = 0; k < 3; ++k)
      m->geom_pos[3 * pole_geom_ + k] = default_geom_pos_[3 * pole_geom_ + k] * l_ratio;
    m->geom_rbound[pole_geom_] = r + l;  // a capsule's bounding sphere
  } else {
    const double kappa = context.values[envs::kKappa];
    for (int b = 0; b < m->nbody; ++b) {
      m->body_mass[b] = kappa * default_mass_[b];
      for (int k = 0; k < 3; ++k)
        m->body_inertia[3 * b + k] = kappa * default_inertia_[3 * b + k];
    }
  }
  mj_setConst(m, d_.get());
  mass_sum_ = 0.0;
  for (int b = 0; b < m->nbody; ++b)
    mass_sum_ += m->body_mass[b];
  ++context_applications_;
}

void MujocoEnv::reset(Eigen::VectorXf& observation) {
  mjModel* m = m_.get();
  mjData* d = d_.get();
  phase_ = Phase::ended;  // until the reset succeeded
  if (!physics_matches_active_ || !(pending_ == active_)) {
    physics_matches_active_ = false;
    apply_physics(pending_);
    active_ = pending_;
    physics_matches_active_ = true;
  }
  mj_resetData(m, d);
  envs::reset_state(spec_, params_, {m->qpos0, static_cast<std::size_t>(m->nq)}, rng_,
                    {d->qpos, static_cast<std::size_t>(m->nq)},
                    {d->qvel, static_cast<std::size_t>(m->nv)});
  mj_forward(m, d);
  for (int w = 0; w < mjNWARNING; ++w)
    warnings_at_reset_[w] = d->warning[w].number;
  steps_ = 0;
  terms_ = {};
  terms_.healthy = healthy();
  phase_ = Phase::running;
  observation.resize(static_cast<Eigen::Index>(info_.observation_space.dim()));
  observe(observation);
}

void MujocoEnv::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  mjModel* m = m_.get();
  if (qpos.size() != static_cast<std::size_t>(m->nq) ||
      qvel.size() != static_cast<std::size_t>(m->nv)) {
    throw Error("mujoco/" + spec_.name + ": set_state needs " + std::to_string(m->nq) +
                " qpos and " + std::to_string(m->nv) + " qvel values");
  }
  std::copy(qpos.begin(), qpos.end(), d_->qpos);
  std::copy(qvel.begin(), qvel.end(), d_->qvel);
  mj_forward(m, d_.get());
}

double MujocoEnv::forward_position() const {
  const mjData* d = d_.get();
  switch (spec_.forward_from) {
    case ForwardFrom::none:
      return 0.0;
    case ForwardFrom::root_slide:
      return d->qpos[0];
    case ForwardFrom::torso_position:
      return d->xpos[3 * torso_];
    case ForwardFrom::center_of_mass: {
      const mjModel* m = m_.get();
      double x = 0.0;
      for (int b = 0; b < m->nbody; ++b)
        x += m->body_mass[b] * d->xipos[3 * b];
      return x / mass_sum_;
    }
  }
  return 0.0;
}

bool MujocoEnv::healthy() const {
  const mjModel* m = m_.get();
  const mjData* d = d_.get();
  return envs::is_healthy(spec_, {d->qpos, static_cast<std::size_t>(m->nq)},
                          {d->qvel, static_cast<std::size_t>(m->nv)});
}

void MujocoEnv::observe(Eigen::VectorXf& observation) const {
  const mjModel* m = m_.get();
  const mjData* d = d_.get();
  float* out = observation.data();
  out += envs::observe_joint_state(spec_, {d->qpos, static_cast<std::size_t>(m->nq)},
                                   {d->qvel, static_cast<std::size_t>(m->nv)}, out);
  if (spec_.task != Task::humanoid)
    return;
  const auto put = [&out](const mjtNum* from, int n) {
    for (int i = 0; i < n; ++i)
      *out++ = static_cast<float>(from[i]);
  };
  put(d->cinert, 10 * m->nbody);
  put(d->cvel, 6 * m->nbody);
  put(d->qfrc_actuator, m->nv);
  put(d->cfrc_ext, 6 * m->nbody);
}

void MujocoEnv::fail_step(const std::string& what) {
  phase_ = Phase::ended;
  last_terminated_ = true;
  throw Error("mujoco/" + spec_.name + ": " + what);
}

// MuJoCo answers a diverging simulation by resetting mjData and counting a warning: an episode
// that silently restarted from qpos0 would corrupt training, so it ends with an error instead.
void MujocoEnv::check_instability() {
  const mjData* d = d_.get();
  for (int w : {mjWARN_BADQACC, mjWARN_BADQVEL, mjWARN_BADQPOS}) {
    if (d->warning[w].number > warnings_at_reset_[w]) {
      const char* kind = w == mjWARN_BADQACC   ? "acceleration"
                         : w == mjWARN_BADQVEL ? "velocity"
                                               : "position";
      fail_step("the simulation became unstable at step " + std::to_string(steps_ + 1) +
                " (MuJoCo found a NaN or huge " + kind + " of dof " +
                std::to_string(d->warning[w].lastinfo) + " and reset its state; context " +
                info_.context_space.format(active_) + ")");
    }
  }
}

void MujocoEnv::step(std::span<const float> action, StepResult& result) {
  if (phase_ != Phase::running) {
    const std::string where = "mujoco/" + spec_.name + ": step() ";
    if (phase_ == Phase::before_first_reset)
      throw Error(where + "before the first reset()");
    throw Error(where + "after the episode ended (" +
                (last_terminated_ ? "terminated" : "truncated") + " at step " +
                std::to_string(steps_) + "); call reset() first");
  }
  if (action.size() != spec_.act_dim) {
    throw Error("mujoco/" + spec_.name + ": action has " + std::to_string(action.size()) +
                " values, the action space has " + std::to_string(spec_.act_dim));
  }
  const mjModel* m = m_.get();
  mjData* d = d_.get();
  const int nu = static_cast<int>(spec_.act_dim);

  if (raw_) {
    // Benchmark mode: MuJoCo clamps ctrl to ctrlrange itself.
    for (int i = 0; i < nu; ++i)
      d->ctrl[i] = action[i];
    try {
      for (int k = 0; k < spec_.frame_skip; ++k)
        mj_step(m, d);
    } catch (...) {
      phase_ = Phase::ended;
      throw;
    }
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

  const double sum_sq =
      envs::clip_action(spec_, "mujoco", action, {d->ctrl, static_cast<std::size_t>(nu)});

  const double x_before = forward_position();
  try {
    for (int k = 0; k < spec_.frame_skip; ++k)
      mj_step(m, d);
    // cfrc_ext is not computed by mj_step (no force sensors): Gymnasium calls this too.
    if (spec_.task == Task::humanoid)
      mj_rnePostConstraint(m, d);
  } catch (...) {
    phase_ = Phase::ended;
    last_terminated_ = true;
    throw;
  }
  check_instability();
  ++steps_;

  const bool is_healthy = healthy();
  terms_ = envs::reward_terms(spec_, params_, x_before, forward_position(), sum_sq, is_healthy);
  result.reward = envs::step_reward(spec_, terms_);
  result.terminated = envs::step_terminates(spec_, params_, is_healthy);
  result.truncated = steps_ >= info_.max_steps;
  // A no-op after the first step: the caller's vector keeps its size and storage.
  result.observation.resize(static_cast<Eigen::Index>(spec_.obs_dim));
  observe(result.observation);
  if (result.done()) {
    phase_ = Phase::ended;
    last_terminated_ = result.terminated;
  }
}

ConfigSchema config_schema() {
  ConfigSchema schema = envs::task_config_schema();
  schema.boolean("raw_physics", false,
                 "benchmarking only: step() runs plain mj_step calls on the model, with no "
                 "observation, reward or termination (bcpo bench env)");
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const envs::TaskSpec& spec = envs::read_task(cfg);
  const envs::TaskParams params = envs::read_task_params(spec, cfg);
  const bool raw = cfg.has("raw_physics") && cfg.boolean("raw_physics");
  return std::make_unique<MujocoEnv>(spec, params, raw);
}

}  // namespace bcpo::mujoco
