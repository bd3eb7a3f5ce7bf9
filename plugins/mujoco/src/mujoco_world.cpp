// MujocoWorld: a task's compiled model and its data as TaskPhysics, contexts written into the
// compiled model from its stored defaults.
#include "mujoco_world.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::mujoco {

namespace {

using envs::Task;

bool close(double a, double b, double tolerance = 1e-9) {
  return std::abs(a - b) <= tolerance * std::max(1.0, std::abs(b));
}

// Rod of half-length l and radius r about its centre of mass.
std::array<double, 3> rod_inertia(double mass, double half_length, double radius) {
  const double across = mass * (2 * half_length) * (2 * half_length) / 12.0;
  return {across, across, mass * radius * radius / 2.0};
}

envs::Vec3 vec3(const mjtNum* v) {
  return {v[0], v[1], v[2]};
}

envs::Vec3 cross(const envs::Vec3& a, const envs::Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// The reader's model with MuJoCo's compiled masses and qpos0 (see MujocoWorld::model).
void adopt_compiled(const mjModel* m, envs::TaskModel& model) {
  for (int b = 0; b < m->nbody; ++b)
    model.bodies[static_cast<std::size_t>(b)].mass = m->body_mass[b];
  model.qpos0.assign(m->qpos0, m->qpos0 + m->nq);
}

}  // namespace

MujocoWorld::MujocoWorld(const envs::TaskSpec& spec, const envs::TaskModel& model)
    : MujocoWorld(spec, model, load_task_model(spec.name)) {}

MujocoWorld::MujocoWorld(const envs::TaskSpec& spec, const envs::TaskModel& model,
                         ModelPtr compiled)
    : spec_(spec), model_(model), m_(std::move(compiled)) {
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
  adopt_compiled(m, model_);
  mj_forward(m, d_.get());
}

// CoordinateEnv indexes qpos, qvel and the bodies by the task spec and the reader's model: the
// compiled model must agree.
void MujocoWorld::check_model() const {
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
  bool same_layout = m->nq == model_.nq && m->nv == model_.nv &&
                     static_cast<std::size_t>(m->nbody) == model_.bodies.size();
  for (int b = 0; same_layout && b < m->nbody; ++b) {
    const char* name = mj_id2name(m, mjOBJ_BODY, b);
    same_layout = model_.bodies[static_cast<std::size_t>(b)].name == (name ? name : "");
  }
  if (!same_layout)
    throw Error(where + "has other bodies, qpos or qvel than bcpo_envs' reading of it");
}

double MujocoWorld::total_mass(const Context& context) const {
  if (spec_.task == Task::cartpole) {
    return default_total_mass_ - default_mass_[cart_] - default_mass_[pole_] +
           context.values[envs::kCartMass] + context.values[envs::kPoleMass];
  }
  return context.values[envs::kKappa] * default_total_mass_;
}

// The context is written from the stored defaults (never from the current values, so contexts
// do not compound); mj_setConst then recomputes the constants MuJoCo derives from masses and
// inertias at compile time (body_subtreemass, dof/body/tendon invweight0, actuator_acc0,
// stat.meaninertia, ...), as a recompiled model would have them.
bool MujocoWorld::set_context(const Context& context) {
  write_context(context);
  mj_setConst(m_.get(), d_.get());
  model_ = envs::model_with_context(envs::task_model(spec_.name), spec_, context);
  adopt_compiled(m_.get(), model_);
  return true;
}

void MujocoWorld::write_context(const Context& context) {
  mjModel* m = m_.get();
  if (spec_.task != Task::cartpole) {
    const double kappa = context.values[envs::kKappa];
    for (int b = 0; b < m->nbody; ++b) {
      m->body_mass[b] = kappa * default_mass_[b];
      for (int k = 0; k < 3; ++k)
        m->body_inertia[3 * b + k] = kappa * default_inertia_[3 * b + k];
    }
    return;
  }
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
}

void MujocoWorld::reset(std::span<const double> qpos, std::span<const double> qvel) {
  const mjModel* m = m_.get();
  mjData* d = d_.get();
  mj_resetData(m, d);
  std::copy(qpos.begin(), qpos.end(), d->qpos);
  std::copy(qvel.begin(), qvel.end(), d->qvel);
  mj_forward(m, d);
  for (int w = 0; w < mjNWARNING; ++w)
    warnings_at_reset_[static_cast<std::size_t>(w)] = d->warning[w].number;
  contact_forces_stale_ = false;  // mj_resetData's, as the first observation had them
}

void MujocoWorld::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  std::copy(qpos.begin(), qpos.end(), d_->qpos);
  std::copy(qvel.begin(), qvel.end(), d_->qvel);
  mj_forward(m_.get(), d_.get());
}

void MujocoWorld::get_state(std::span<double> qpos, std::span<double> qvel) const {
  std::copy(d_->qpos, d_->qpos + qpos.size(), qpos.begin());
  std::copy(d_->qvel, d_->qvel + qvel.size(), qvel.begin());
}

void MujocoWorld::step(std::span<const double> ctrl) {
  std::copy(ctrl.begin(), ctrl.end(), d_->ctrl);
  mj_step(m_.get(), d_.get());
  contact_forces_stale_ = true;
}

envs::BodyPose MujocoWorld::body_pose(int body) const {
  const mjData* d = d_.get();
  envs::BodyPose pose;
  pose.origin = vec3(d->xpos + 3 * body);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      pose.rotation[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
          d->xmat[9 * body + 3 * i + j];
  pose.com = vec3(d->xipos + 3 * body);
  // cvel: (angular, linear) velocity at the subtree centre of mass of the body's root.
  pose.angular = vec3(d->cvel + 6 * body);
  const envs::Vec3 at = vec3(d->subtree_com + 3 * m_->body_rootid[body]);
  const envs::Vec3 spin =
      cross(pose.angular, {pose.com[0] - at[0], pose.com[1] - at[1], pose.com[2] - at[2]});
  for (std::size_t k = 0; k < 3; ++k)
    pose.com_velocity[k] = d->cvel[6 * body + 3 + static_cast<int>(k)] + spin[k];
  return pose;
}

std::span<const double> MujocoWorld::actuator_forces() const {
  return {d_->qfrc_actuator, static_cast<std::size_t>(m_->nv)};
}

std::array<envs::Vec3, 2> MujocoWorld::contact_wrench(int body) const {
  update_contact_forces();
  const mjData* d = d_.get();
  // cfrc_ext is about the subtree centre of mass of the body's root: moved to the body's own.
  const envs::Vec3 torque = vec3(d->cfrc_ext + 6 * body);
  const envs::Vec3 force = vec3(d->cfrc_ext + 6 * body + 3);
  const envs::Vec3 at = vec3(d->subtree_com + 3 * m_->body_rootid[body]);
  const envs::Vec3 com = vec3(d->xipos + 3 * body);
  const envs::Vec3 shift = cross({at[0] - com[0], at[1] - com[1], at[2] - com[2]}, force);
  return {envs::Vec3{torque[0] + shift[0], torque[1] + shift[1], torque[2] + shift[2]}, force};
}

// MuJoCo answers a diverging simulation by resetting mjData and counting a warning: an episode
// that silently restarted from qpos0 would corrupt training, so it ends with an error instead.
std::string MujocoWorld::divergence(std::span<const double> /*qpos*/,
                                    std::span<const double> /*qvel*/) const {
  const mjData* d = d_.get();
  for (int w : {mjWARN_BADQACC, mjWARN_BADQVEL, mjWARN_BADQPOS}) {
    if (d->warning[w].number > warnings_at_reset_[static_cast<std::size_t>(w)]) {
      const char* kind = w == mjWARN_BADQACC   ? "acceleration"
                         : w == mjWARN_BADQVEL ? "velocity"
                                               : "position";
      return std::string("MuJoCo found a NaN or huge ") + kind + " of dof " +
             std::to_string(d->warning[w].lastinfo) + " and reset its state";
    }
  }
  return {};
}

// The world body (mass 0 at the origin) adds an exact 0; the loop is the one the MuJoCo env had
// before CoordinateEnv, so its vectorized arithmetic gives the same bits.
double MujocoWorld::mass_moment_x() const {
  const mjModel* m = m_.get();
  const mjData* d = d_.get();
  double x = 0.0;
  for (int b = 0; b < m->nbody; ++b)
    x += m->body_mass[b] * d->xipos[3 * b];
  return x;
}

// MuJoCo's own com-based arrays, as Gymnasium v4 observes them.
bool MujocoWorld::observe_com_blocks(float* out) const {
  update_contact_forces();
  const mjModel* m = m_.get();
  const mjData* d = d_.get();
  const auto put = [&out](const mjtNum* from, int n) {
    for (int i = 0; i < n; ++i)
      *out++ = static_cast<float>(from[i]);
  };
  put(d->cinert, 10 * m->nbody);
  put(d->cvel, 6 * m->nbody);
  put(d->qfrc_actuator, m->nv);
  put(d->cfrc_ext, 6 * m->nbody);
  return true;
}

void MujocoWorld::update_contact_forces() const {
  if (!contact_forces_stale_)
    return;
  mj_rnePostConstraint(m_.get(), d_.get());
  contact_forces_stale_ = false;
}

}  // namespace bcpo::mujoco
