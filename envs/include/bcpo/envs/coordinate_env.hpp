#pragma once
// The Env of an engine that simulates a task's TaskModel in MuJoCo's generalized coordinates: a
// backend supplies only its engine behind TaskPhysics ("state in, state out"); CoordinateEnv
// does everything else once for every such backend: spaces, contexts (a new TaskPhysics per
// context, built from model_with_context, unless the engine changes its own in place), seeding
// and reset noise, the observation (Humanoid's com-based per-body blocks included), rewards,
// health and termination from the task rules, the step contract, the raw-physics mode and the
// instability check.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bcpo/env.hpp"
#include "bcpo/envs/task_config.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_rules.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::envs {

// Where the engine has one body (MuJoCo's xpos/xmat, xipos and the body's velocities).
struct BodyPose {
  Vec3 origin{};        // the body frame's origin
  Mat3 rotation{};      // body frame to world
  Vec3 com{};           // centre of mass
  Vec3 angular{};       // angular velocity, world frame
  Vec3 com_velocity{};  // linear velocity of the centre of mass, world frame
};

// One engine's simulation of one TaskModel.
class TaskPhysics {
 public:
  virtual ~TaskPhysics() = default;
  virtual const TaskModel& model() const = 0;
  // qpos and qvel in MuJoCo's layout of model() (nq, nv values).
  virtual void set_state(std::span<const double> qpos, std::span<const double> qvel) = 0;
  virtual void get_state(std::span<double> qpos, std::span<double> qvel) const = 0;
  // One physics step of model().timestep under the actuators' controls (clipped already).
  virtual void step(std::span<const double> ctrl) = 0;
  // Per body (0 = the world), after the last set_state or step.
  virtual BodyPose body_pose(int body) const = 0;
  // Joint forces of the actuators in the last step, per dof (MuJoCo's qfrc_actuator).
  virtual std::span<const double> actuator_forces() const = 0;
  // Contact wrench on a body in the last step, world frame, about its centre of mass:
  // (torque, force).
  virtual std::array<Vec3, 2> contact_wrench(int body) const = 0;

  // Optional hooks; the defaults suit an engine rebuilt per context with no state beyond
  // (qpos, qvel). MuJoCo overrides them to keep its own arithmetic and checks.

  // Changes the parameters in place for a context and returns true (MuJoCo: the compiled model's
  // masses, then mj_setConst; model() follows); false: CoordinateEnv builds a new TaskPhysics
  // from model_with_context.
  virtual bool set_context(const Context& /*context*/) { return false; }
  // Starts an episode in this state: an engine with solver state carried from step to step
  // clears it here (MuJoCo's mj_resetData: warm start, time, warning counters).
  virtual void reset(std::span<const double> qpos, std::span<const double> qvel) {
    set_state(qpos, qvel);
  }
  // Why the last step diverged ("qpos[3] = inf"), or empty. The default checks every qpos and
  // qvel value against MuJoCo's mjMAXVAL.
  virtual std::string divergence(std::span<const double> qpos, std::span<const double> qvel) const;
  // Sum over the bodies of mass * x of the centre of mass (Humanoid's forward position is it over
  // the total mass). MuJoCo keeps its own loop over its arrays: the compiler vectorizes that one
  // (rounded products, then the sum), and the default's fused multiply-adds differ in the last bit.
  virtual double mass_moment_x() const;
  // Writes Humanoid's com-based blocks (cinert, cvel, qfrc_actuator, cfrc_ext) from the engine's
  // own values and returns true; false: CoordinateEnv computes them from body_pose,
  // actuator_forces and contact_wrench.
  virtual bool observe_com_blocks(float* /*out*/) const { return false; }
};

using PhysicsFactory = std::function<std::unique_ptr<TaskPhysics>(const TaskModel&)>;

class CoordinateEnv : public Env {
 public:
  // `backend` names the engine in EnvInfo and in every message ("bullet"). `raw_physics`: the
  // benchmark mode (bcpo bench env): step() only clips the action and runs frame_skip physics
  // steps, with no observation, reward, health or instability check.
  CoordinateEnv(std::string backend, const TaskSpec& spec, const TaskParams& params,
                PhysicsFactory factory, bool raw_physics = false);
  ~CoordinateEnv() override;

  const EnvInfo& info() const override { return info_; }
  const Context& context() const override;
  void seed(std::uint64_t seed) override;
  void reset(Eigen::VectorXf& observation) override;
  void step(std::span<const float> action, StepResult& result) override;
  double total_mass() const override;
  std::span<const double> generalized_coordinates() const override { return qpos_; }

  const TaskSpec& spec() const { return spec_; }
  const TaskParams& params() const { return params_; }
  bool raw_physics() const { return raw_; }
  int steps() const { return steps_; }

  // Test hooks.
  const TaskPhysics& physics() const { return *physics_; }
  std::span<const double> qpos() const { return qpos_; }
  std::span<const double> qvel() const { return qvel_; }
  // Sets qpos and qvel of the running episode (as Gymnasium's set_state); the sizes must be the
  // model's nq and nv.
  void set_state(std::span<const double> qpos, std::span<const double> qvel);
  void observe(Eigen::VectorXf& observation) const;
  bool healthy() const;
  const RewardTerms& last_reward_terms() const { return terms_; }
  // How often the physics was rebuilt (or changed in place) for a new context.
  int context_applications() const { return context_applications_; }

 protected:
  void apply_context(const Context& context) override { pending_ = context; }
  // For a backend's test hooks into its engine (MuJoCo's mjData).
  TaskPhysics& mutable_physics() { return *physics_; }

 private:
  enum class Phase { before_first_reset, running, ended };

  void rebuild(const Context& context);
  double forward_position() const;
  void observe_humanoid_blocks(float* out) const;
  void check_instability();
  [[noreturn]] void fail_step(const std::string& what);

  std::string backend_;
  const TaskSpec& spec_;
  TaskParams params_;
  PhysicsFactory factory_;
  bool raw_ = false;
  EnvInfo info_;
  const TaskModel& defaults_;  // the model at the default context
  std::unique_ptr<TaskPhysics> physics_;
  bool physics_current_ = false;  // physics_ simulates active_ (false after a failed change)
  std::vector<double> qpos_, qvel_, ctrl_;
  int torso_ = -1;
  double mass_sum_ = 0.0;

  Context pending_;
  Context active_;
  int context_applications_ = 0;
  Rng rng_;
  int steps_ = 0;
  Phase phase_ = Phase::before_first_reset;
  bool last_terminated_ = false;
  RewardTerms terms_;
  mutable std::vector<BodyPose> poses_;  // Humanoid's observation: per body, this step
};

}  // namespace bcpo::envs
