#pragma once
// Internal to the MuJoCo backend: one task's compiled MuJoCo model and data behind
// envs::TaskPhysics, so that CoordinateEnv (bcpo_envs) runs the task rules, the step contract and
// the raw-physics mode on it as on every other engine. It overrides TaskPhysics' hooks to keep
// MuJoCo's own ways: contexts written into the compiled model in place, mj_resetData at a reset,
// MuJoCo's instability warnings, and Humanoid's com-based blocks from mjData.
#include <array>
#include <span>
#include <string>
#include <vector>

#include "bcpo/context.hpp"
#include "bcpo/envs/coordinate_env.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "mujoco_model.hpp"

namespace bcpo::mujoco {

class MujocoWorld final : public envs::TaskPhysics {
 public:
  // Compiles the task's embedded MJCF (the default context's physics) and checks it against the
  // spec. `model` is the reader's model at the default context.
  MujocoWorld(const envs::TaskSpec& spec, const envs::TaskModel& model);
  // The same over a model compiled from the task's MJCF with visual additions only (the
  // renderer's light, sky and floor texture), checked like the embedded one.
  MujocoWorld(const envs::TaskSpec& spec, const envs::TaskModel& model, ModelPtr compiled);

  // The reader's model under the current context, with the body masses and qpos0 MuJoCo
  // compiled: they differ from the reader's in the last digits, and CoordinateEnv's sums
  // (centre of mass, mass of the episode) must be MuJoCo's.
  const envs::TaskModel& model() const override { return model_; }
  // Copies qpos and qvel into mjData and recomputes the derived state (mj_forward).
  void set_state(std::span<const double> qpos, std::span<const double> qvel) override;
  void get_state(std::span<double> qpos, std::span<double> qvel) const override;
  // ctrl into mjData, one mj_step (MuJoCo clamps ctrl to ctrlrange itself).
  void step(std::span<const double> ctrl) override;
  envs::BodyPose body_pose(int body) const override;
  std::span<const double> actuator_forces() const override;
  std::array<envs::Vec3, 2> contact_wrench(int body) const override;

  bool set_context(const Context& context) override;
  void reset(std::span<const double> qpos, std::span<const double> qvel) override;
  std::string divergence(std::span<const double> qpos, std::span<const double> qvel) const override;
  double mass_moment_x() const override;
  bool observe_com_blocks(float* out) const override;

  // Sum of the body masses under `context`: kappa * the compiled model's total, or for CartPole
  // the cart and pole masses (and the other bodies' defaults).
  double total_mass(const Context& context) const;

  const mjModel* mj_model() const { return m_.get(); }
  mjData* mj_data() { return d_.get(); }
  const mjData* mj_data() const { return d_.get(); }

 private:
  void check_model() const;
  void write_context(const Context& context);
  // cfrc_ext after the last step (see observe_com_blocks).
  void update_contact_forces() const;

  const envs::TaskSpec& spec_;
  envs::TaskModel model_;
  ModelPtr m_;
  DataPtr d_;

  // The compiled model's values, from which every context is applied.
  std::vector<double> default_mass_;
  std::vector<double> default_inertia_;  // 3 per body
  std::vector<double> default_ipos_;     // 3 per body
  std::vector<double> default_geom_size_;
  std::vector<double> default_geom_pos_;
  std::vector<double> default_geom_rbound_;
  double default_total_mass_ = 0.0;
  int cart_ = -1, pole_ = -1, pole_geom_ = -1;  // CartPole
  int torso_ = -1;                              // checked for Ant's forward position

  std::array<int, mjNWARNING> warnings_at_reset_{};
  // mj_step leaves cfrc_ext alone (no force sensors); mj_rnePostConstraint computes it once an
  // observation needs it, as Gymnasium calls it after the physics steps of an env step.
  mutable bool contact_forces_stale_ = false;
};

}  // namespace bcpo::mujoco
