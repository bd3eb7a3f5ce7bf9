#pragma once
// The six benchmark tasks, described independently of any physics engine: names, spaces and
// observation layouts, frame skip and time limit, reward weights, health rules, reset noise and
// context features. A physics backend (mujoco, bullet, box2d) simulates a task; what an
// observation holds, how the reward is made and when an episode ends come from here, so that
// configs, policies and results transfer between backends.
//
// The facts follow Gymnasium's "-v4" MuJoCo tasks and the classic CartPole, as the BCPO paper
// uses them (locomotion: a global mass scale kappa; CartPole: pole mass, pole length, cart mass).
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bcpo/context.hpp"

namespace bcpo::envs {

enum class Task { cartpole, hopper, walker2d, halfcheetah, ant, humanoid };

// How a reset perturbs the initial state: init + U(-s, s), or init + s * N(0, 1).
enum class NoiseKind { uniform, normal };

// Where the forward velocity of the reward is measured (x_velocity = (x_after - x_before) / dt).
enum class ForwardFrom {
  none,            // CartPole: +1 per step instead
  root_slide,      // qpos[0], the root's x slide joint (planar walkers)
  torso_position,  // the torso body's world x position (Ant)
  center_of_mass,  // the mass-weighted mean x of all bodies (Humanoid)
};

// One block of the observation vector, in order.
struct ObsBlock {
  std::string name;  // e.g. "qpos[1:]", "clip(qvel, -10, 10)", "cinert"
  std::size_t size = 0;
};

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// When a locomotion task is "healthy" (the episode terminates once it is not, unless
// terminate_when_unhealthy is false). Bounds are exclusive unless `inclusive`.
struct HealthRule {
  bool can_be_unhealthy = false;  // false: never terminates (HalfCheetah)
  Range height{-kInf, kInf};      // torso height (qpos[1] planar, qpos[2] free root)
  std::optional<Range> angle;     // torso pitch, qpos[2] of the planar walkers
  std::optional<Range> state;     // every element of (qpos[2:], qvel) (Hopper)
  bool require_finite = false;    // every element of (qpos, qvel) finite (Ant)
  bool inclusive = false;         // bounds included (Ant: 0.2 <= z <= 1.0)

  bool within(const Range& r, double x) const {
    return inclusive ? (x >= r.low && x <= r.high) : (x > r.low && x < r.high);
  }
};

// CartPole's failure thresholds (terminated beyond them).
struct CartPoleLimits {
  double x_threshold = 2.4;                                              // m
  double theta_threshold = 12.0 * 2.0 * 3.14159265358979323846 / 360.0;  // rad
};

struct TaskSpec {
  Task task = Task::hopper;
  std::string name;   // config name: "hopper"
  std::string title;  // "Hopper"
  std::string description;

  std::size_t obs_dim = 0;
  std::vector<ObsBlock> obs_layout;  // sizes sum to obs_dim
  std::size_t act_dim = 0;
  float act_low = -1.0f;  // every actuator has the same bounds
  float act_high = 1.0f;
  double velocity_clip = kInf;  // |qvel| clipped in the observation (Hopper, Walker2d: 10)

  double timestep = 0.0;  // s per physics step (the models' own option)
  int frame_skip = 1;     // physics steps per control step
  double dt() const { return timestep * frame_skip; }
  int max_steps = 1000;

  double reset_noise_scale = 0.0;
  NoiseKind qpos_noise = NoiseKind::uniform;
  NoiseKind qvel_noise = NoiseKind::uniform;

  ForwardFrom forward_from = ForwardFrom::none;
  double forward_reward_weight = 0.0;
  std::optional<double> healthy_reward;    // absent: the task has none (HalfCheetah, CartPole)
  std::optional<double> ctrl_cost_weight;  // absent: no control cost (CartPole)
  double alive_bonus = 0.0;                // CartPole: +1 per step, the terminating one included

  HealthRule health;
  std::optional<CartPoleLimits> cartpole;  // CartPole only

  std::vector<ContextFeature> context_features;
  ContextSpace context_space() const { return ContextSpace(context_features); }
};

// The six tasks, in a fixed order: cartpole, hopper, walker2d, halfcheetah, ant, humanoid.
const std::vector<TaskSpec>& all_tasks();
std::vector<std::string> task_names();
// Throws bcpo::Error naming the known tasks (and the closest one) when `name` is not one.
const TaskSpec& task_spec(std::string_view name);
const TaskSpec& task_spec(Task task);

// The locomotion context: kappa scales every body's mass and inertia. Default 1, valid
// [0.01, 10], train [0.75, 2], ood [0.5, 2.5], extreme [0.1, 5].
ContextFeature kappa_feature();
// CartPole's features (pole_mass, pole_length (half length), cart_mass): train = default x
// [0.75, 2], ood x [0.5, 2.5], extreme x [0.1, 5], valid x [0.05, 10], as the native backend.
std::vector<ContextFeature> cartpole_features();

// Context feature indices.
inline constexpr std::size_t kKappa = 0;
inline constexpr std::size_t kPoleMass = 0;
inline constexpr std::size_t kPoleLength = 1;
inline constexpr std::size_t kCartMass = 2;

}  // namespace bcpo::envs
