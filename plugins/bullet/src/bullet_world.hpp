#pragma once
// Internal to the Bullet backend: one task's engine-neutral model (bcpo/envs/task_model.hpp) as a
// Bullet 3 btMultiBody in reduced coordinates, with MuJoCo's generalized coordinates in and out.
//
// The tree: a fixed base at the world origin (planar walkers, CartPole) or the free-jointed
// body as a floating base (Ant, Humanoid). A body with n hinge/slide joints becomes n links in a
// chain: n - 1 massless links, then one carrying the body's mass, so the joints compose in MJCF
// order exactly as MuJoCo composes them; a body without joints is a fixed link. Every link's
// frame is centred at its centre of mass along the principal axes of its inertia (Bullet needs a
// diagonal inertia). Bullet's joint coordinate is qpos - qpos0 (MJCF's ref).
#include <array>
#include <memory>
#include <span>
#include <vector>

#include "bcpo/envs/coordinate_env.hpp"
#include "bcpo/envs/task_model.hpp"

class btMultiBody;
class btMultiBodyDynamicsWorld;

namespace bcpo::bullet {

// A hinge's armature (MuJoCo's rotor inertia: A on the joint's own diagonal of the mass matrix)
// is a world-fixed rotor of inertia A geared 1:1 to the joint (plugins/bullet/README.md).
struct WorldOptions {
  int solver_iterations = 50;  // Bullet's constraint-solver iterations per physics step
  // Constraint force mixing of the friction rows. MuJoCo's soft friction creeps under a lasting
  // tangential load, Bullet's (0) holds: HalfCheetah then rests 2.8 cm higher than on MuJoCo,
  // with its legs pre-loaded by the landing; 1e-2 settles within 3 mm of MuJoCo's rest.
  double friction_cfm = 1e-2;
};

using envs::BodyPose;

class BulletWorld final : public envs::TaskPhysics {
 public:
  BulletWorld(const envs::TaskModel& model, const WorldOptions& options);
  ~BulletWorld() override;
  BulletWorld(const BulletWorld&) = delete;
  BulletWorld& operator=(const BulletWorld&) = delete;

  const envs::TaskModel& model() const override { return model_; }
  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }

  // Sets the state (qpos, qvel as MuJoCo lays them out), updates the links' and colliders'
  // transforms, and forgets cached contacts (so a reset is a function of the state only).
  void set_state(std::span<const double> qpos, std::span<const double> qvel) override;
  void get_state(std::span<double> qpos, std::span<double> qvel) const override;

  // One physics step of model().timestep: actuator torques gear * ctrl, joint damping and
  // stiffness as joint torques, then Bullet's step (contacts, limits, integration).
  void step(std::span<const double> ctrl) override;

  // Per body (0 = the world): pose and velocities after the last set_state or step.
  BodyPose body_pose(int body) const override;
  // The joint torques of the actuators in the last step, per degree of freedom (qfrc_actuator).
  std::span<const double> actuator_forces() const override { return actuator_forces_; }
  // External (contact) wrench on each body in the last physics step, world frame, about the
  // body's centre of mass: (torque, force) per body.
  std::array<envs::Vec3, 2> contact_wrench(int body) const override;
  // Sum of the link masses as Bullet has them.
  double total_mass() const;

 private:
  struct Link;  // one Bullet link (or the base) and what it stands for
  struct Engine;

  void build(const WorldOptions& options);
  // The links' world poses and velocities, recomputed only when asked for after a step: a
  // control step of several physics steps pays once.
  void refresh_kinematics() const;
  int last_link_of(int body) const { return body_last_link_[static_cast<std::size_t>(body)]; }

  envs::TaskModel model_;
  std::unique_ptr<Engine> engine_;
  mutable std::vector<Link> links_;  // index 0 is the base (poses refreshed on demand)
  mutable bool kinematics_stale_ = true;
  std::vector<int> body_last_link_;         // per body: the link carrying its mass (0 = base)
  std::vector<int> joint_link_;             // per model joint: its link (0 = the free base)
  std::vector<int> rotor_joints_;           // per rotor link: its model joint
  std::vector<double> actuator_forces_;     // per dof
  std::vector<envs::Mat3> body_principal_;  // per body: link frame in the body frame
  bool floating_base_ = false;
  int base_body_ = 0;
};

}  // namespace bcpo::bullet
