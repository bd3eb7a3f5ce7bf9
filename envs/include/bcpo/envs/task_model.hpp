#pragma once
// The engine-neutral model of a task: what the project's MJCF files (envs/mujoco/*.xml) describe,
// read without MuJoCo. The Bullet and Box2D backends build their worlds from it; the MuJoCo
// backend compiles the XML itself, and the tests check that both readings agree (masses, centres
// of mass and inertias to 1e-6).
//
// The reader accepts the subset of MJCF the project's models use and refuses everything else with
// the file, line and element or attribute, so nothing in a model is silently dropped:
//   <mujoco model> <compiler angle inertiafromgeom settotalmass> <option timestep gravity
//   integrator solver iterations> <option><flag contact/></option> <size nstack> <default> with
//   nested classes for joint, geom and motor, <worldbody>, <body name pos quat>, <joint> (hinge,
//   slide, free), <geom> (plane, sphere, capsule, box; pos, quat, axisangle, fromto, size, density,
//   mass, friction, contype, conaffinity, and solver attributes that only MuJoCo uses), <inertial
//   pos mass diaginertia>, <actuator><motor joint gear ctrlrange ctrllimited>, and <tendon><fixed>
//   couplings without stiffness, damping or limits (which exert no force in MuJoCo).
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bcpo/context.hpp"

namespace bcpo::envs {

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;  // w, x, y, z (MuJoCo's order)
using Mat3 = std::array<std::array<double, 3>, 3>;

enum class GeomType { plane, sphere, capsule, box };
enum class JointType { hinge, slide, free };

// Where in a model file something was written, for error messages and diagnostics.
struct SourceLine {
  std::string file;
  int line = 0;
  std::string where() const { return file + ":" + std::to_string(line); }
};

struct ModelGeom {
  std::string name;  // may be empty
  GeomType type = GeomType::sphere;
  int body = 0;            // 0: the world (a static geom: the floor, CartPole's rail)
  Vec3 pos{};              // in the body's frame
  Quat quat{1, 0, 0, 0};   // in the body's frame; a capsule's axis is the frame's z axis
  double radius = 0;       // sphere, capsule
  double half_length = 0;  // capsule: half the length of its cylinder
  Vec3 half_extents{};     // box
  double mass = 0;         // from density x volume or the mass attribute (0 for planes)
  double friction = 1.0;   // sliding friction
  int contype = 1;         // MuJoCo's collision bits: two geoms may touch when
  int conaffinity = 1;     // (contype_a & conaffinity_b) || (contype_b & conaffinity_a)
  bool collides = true;    // contype or conaffinity non-zero
  SourceLine source;
};

struct ModelJoint {
  std::string name;
  JointType type = JointType::hinge;
  int body = 0;
  Vec3 pos{};                  // anchor, in the body's frame
  Vec3 axis{0, 0, 1};          // unit, in the body's frame (hinge, slide)
  std::optional<Range> range;  // rad (hinge) or m (slide); absent when not limited
  double damping = 0;
  double armature = 0;
  double stiffness = 0;
  double springref = 0;
  double ref = 0;        // qpos0 of a hinge or slide
  int qpos_address = 0;  // first index into qpos (a free joint has 7)
  int dof_address = 0;   // first index into qvel (a free joint has 6)
  SourceLine source;
};

struct ModelBody {
  std::string name;
  int parent = -1;        // -1 for the world (index 0)
  Vec3 pos{};             // in the parent's frame
  Quat quat{1, 0, 0, 0};  // in the parent's frame
  Vec3 world_pos{};       // at qpos0
  Quat world_quat{1, 0, 0, 0};
  double mass = 0;
  Vec3 com{};               // centre of mass, in the body's frame
  Mat3 inertia{};           // about the centre of mass, in the body's frame
  std::vector<int> joints;  // in the order MJCF lists them (MuJoCo applies them in this order)
  std::vector<int> geoms;
  SourceLine source;
};

struct ModelActuator {
  std::string name;
  int joint = 0;
  double gear = 1;
  Range ctrlrange{-1, 1};
  SourceLine source;
};

struct TaskModel {
  std::string name;  // the model attribute: "bcpo_hopper"
  std::string file;  // "hopper.xml"
  double timestep = 0.002;
  Vec3 gravity{0, 0, -9.81};
  std::string integrator = "Euler";
  bool contact = true;            // false when <flag contact="disable"/>
  std::vector<ModelBody> bodies;  // 0 is the world; a parent always comes before its children
  std::vector<ModelJoint> joints;
  std::vector<ModelGeom> geoms;
  std::vector<ModelActuator> actuators;
  int nq = 0;
  int nv = 0;
  std::vector<double> qpos0;

  double total_mass() const;
  // Multiplies every body's (and geom's) mass and inertia: settotalmass, kappa.
  void scale_masses(double factor);
  // -1 when there is no body of that name.
  int body_index(std::string_view name) const;
  int joint_index(std::string_view name) const;
  int geom_index(std::string_view name) const;
};

// Reads MJCF text; `file` names it in errors ("hopper.xml:31: <geom> ..."). Throws bcpo::Error
// with file:line and the element for anything outside the subset above, a missing or malformed
// attribute, or an inconsistent model (a joint on the world, a motor on an unknown joint).
TaskModel read_mjcf(std::string_view xml, const std::string& file);

// The project's own MJCF text of a task (embedded in the library: no data files), and its model.
struct EmbeddedMjcf {
  std::string_view task;  // "hopper"
  std::string_view file;  // "hopper.xml"
  std::string_view xml;
};
const std::vector<EmbeddedMjcf>& embedded_mjcf();
std::string_view task_mjcf(std::string_view task);   // throws bcpo::Error for an unknown task
const TaskModel& task_model(std::string_view task);  // read once, then shared

struct TaskSpec;
// The model under a context, from the model at the default context (never compounding):
// locomotion tasks scale every body's mass and inertia by kappa; CartPole sets the cart's mass
// (its inertia in proportion), the pole's mass, and the pole's half-length (its geom, centre of
// mass and the inertia of a thin rod of the capsule's radius, about its centre of mass).
TaskModel model_with_context(const TaskModel& defaults, const TaskSpec& spec,
                             const Context& context);

// 3-vector and rotation helpers the backends share.
Mat3 quat_to_matrix(const Quat& q);
Quat quat_multiply(const Quat& a, const Quat& b);
Vec3 rotate(const Quat& q, const Vec3& v);

}  // namespace bcpo::envs
