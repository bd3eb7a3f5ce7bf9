#pragma once
// Internal to the Box2D backend: one planar task's engine-neutral model (bcpo/envs/task_model.hpp)
// as a Box2D 2.4 world in the x-z plane, with MuJoCo's generalized coordinates in and out.
//
// MuJoCo's x-z plane is Box2D's x-y plane. A body turned by pitch phi about MuJoCo's y axis has
// the Box2D angle -phi (Box2D's z axis, out of its page, is MuJoCo's -y), so a hinge about y
// reads q = ref - joint angle and one about -y q = ref + joint angle. The planar root (slide x,
// slide z, hinge y) is a free Box2D body; CartPole's cart is a prismatic joint to the ground.
#include <array>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "bcpo/envs/coordinate_env.hpp"
#include "bcpo/envs/task_model.hpp"

class b2Body;
class b2Joint;
class b2World;

namespace bcpo::box2d {

struct WorldOptions {
  int velocity_iterations = 10;  // Box2D's velocity and position solver iterations per step
  int position_iterations = 10;
};

class Box2dWorld final : public envs::TaskPhysics {
 public:
  Box2dWorld(const envs::TaskModel& model, const WorldOptions& options);
  ~Box2dWorld() override;
  Box2dWorld(const Box2dWorld&) = delete;
  Box2dWorld& operator=(const Box2dWorld&) = delete;

  const envs::TaskModel& model() const override { return model_; }
  // Rebuilds the world and places every body, so that the state alone (not Box2D's warm-start
  // caches of contacts and joints) decides what follows.
  void set_state(std::span<const double> qpos, std::span<const double> qvel) override;
  void get_state(std::span<double> qpos, std::span<double> qvel) const override;
  void step(std::span<const double> ctrl) override;
  envs::BodyPose body_pose(int body) const override;
  std::span<const double> actuator_forces() const override { return actuator_forces_; }
  // Box2D simulates no task that observes contact forces: zeros.
  std::array<envs::Vec3, 2> contact_wrench(int body) const override;

  // Box2D's own view, for tests: the mass and rotational inertia about the centre of mass.
  double body_mass(int body) const;
  double body_inertia(int body) const;
  double total_mass() const;

 private:
  struct Joint;  // a model hinge or slide and how Box2D holds it
  struct Engine;

  void build();
  double joint_position(const Joint& j) const;
  double joint_speed(const Joint& j) const;

  envs::TaskModel model_;
  WorldOptions options_;
  std::unique_ptr<Engine> engine_;
  std::vector<Joint> joints_;
  std::vector<std::pair<b2Body*, int>> rotors_;  // each rotor and the index of its joint
  std::vector<double> actuator_forces_;          // per dof
  int root_body_ = -1;                           // the free body (planar walkers), -1 for CartPole
  std::array<int, 3> root_joints_{-1, -1, -1};   // slide x, slide z, hinge y
};

}  // namespace bcpo::box2d
