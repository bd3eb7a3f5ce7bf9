// The facts of the six tasks (Gymnasium -v4 MuJoCo tasks and the classic CartPole).
#include "bcpo/envs/task_spec.hpp"

#include <utility>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"

namespace bcpo::envs {

namespace {

// A feature whose ranges are fixed multiples of its default (the native backend's CartPole).
ContextFeature scaled_feature(std::string name, std::string unit, std::string description,
                              double d) {
  return {std::move(name),    std::move(unit),     std::move(description), d,
          {0.05 * d, 10 * d}, {0.75 * d, 2.0 * d}, {0.5 * d, 2.5 * d},     {0.1 * d, 5.0 * d}};
}

TaskSpec cartpole() {
  TaskSpec s;
  s.task = Task::cartpole;
  s.name = "cartpole";
  s.title = "CartPole";
  s.description = "push a cart on a track to keep a hinged pole upright (continuous force)";
  s.obs_dim = 4;
  s.obs_layout = {{"x", 1}, {"x_dot", 1}, {"theta", 1}, {"theta_dot", 1}};
  s.act_dim = 1;  // force = 10 N * a
  s.timestep = 0.01;
  s.frame_skip = 2;  // dt = tau = 0.02 s
  s.max_steps = 500;
  s.reset_noise_scale = 0.05;
  s.alive_bonus = 1.0;
  s.cartpole = CartPoleLimits{};
  s.context_features = cartpole_features();
  return s;
}

TaskSpec hopper() {
  TaskSpec s;
  s.task = Task::hopper;
  s.name = "hopper";
  s.title = "Hopper";
  s.description = "a one-legged planar robot hopping forward";
  s.obs_dim = 11;
  s.obs_layout = {{"qpos[1:]", 5}, {"clip(qvel, -10, 10)", 6}};
  s.act_dim = 3;
  s.velocity_clip = 10.0;
  s.timestep = 0.002;
  s.frame_skip = 4;
  s.reset_noise_scale = 5e-3;
  s.forward_from = ForwardFrom::root_slide;
  s.forward_reward_weight = 1.0;
  s.healthy_reward = 1.0;
  s.ctrl_cost_weight = 1e-3;
  s.health.can_be_unhealthy = true;
  s.health.height = {0.7, kInf};
  s.health.angle = Range{-0.2, 0.2};
  s.health.state = Range{-100.0, 100.0};
  s.context_features = {kappa_feature()};
  return s;
}

TaskSpec walker2d() {
  TaskSpec s;
  s.task = Task::walker2d;
  s.name = "walker2d";
  s.title = "Walker2d";
  s.description = "a two-legged planar robot walking forward";
  s.obs_dim = 17;
  s.obs_layout = {{"qpos[1:]", 8}, {"clip(qvel, -10, 10)", 9}};
  s.act_dim = 6;
  s.velocity_clip = 10.0;
  s.timestep = 0.002;
  s.frame_skip = 4;
  s.reset_noise_scale = 5e-3;
  s.forward_from = ForwardFrom::root_slide;
  s.forward_reward_weight = 1.0;
  s.healthy_reward = 1.0;
  s.ctrl_cost_weight = 1e-3;
  s.health.can_be_unhealthy = true;
  s.health.height = {0.8, 2.0};
  s.health.angle = Range{-1.0, 1.0};
  s.context_features = {kappa_feature()};
  return s;
}

TaskSpec halfcheetah() {
  TaskSpec s;
  s.task = Task::halfcheetah;
  s.name = "halfcheetah";
  s.title = "HalfCheetah";
  s.description = "a planar cheetah running forward; never terminates";
  s.obs_dim = 17;
  s.obs_layout = {{"qpos[1:]", 8}, {"qvel", 9}};
  s.act_dim = 6;
  s.timestep = 0.01;
  s.frame_skip = 5;
  s.reset_noise_scale = 0.1;
  s.qvel_noise = NoiseKind::normal;
  s.forward_from = ForwardFrom::root_slide;
  s.forward_reward_weight = 1.0;
  s.ctrl_cost_weight = 0.1;
  s.context_features = {kappa_feature()};
  return s;
}

TaskSpec ant() {
  TaskSpec s;
  s.task = Task::ant;
  s.name = "ant";
  s.title = "Ant";
  s.description = "a four-legged robot walking forward (no contact forces in the observation)";
  s.obs_dim = 27;
  s.obs_layout = {{"qpos[2:]", 13}, {"qvel", 14}};
  s.act_dim = 8;
  s.timestep = 0.01;
  s.frame_skip = 5;
  s.reset_noise_scale = 0.1;
  s.qvel_noise = NoiseKind::normal;
  s.forward_from = ForwardFrom::torso_position;
  s.forward_reward_weight = 1.0;
  s.healthy_reward = 1.0;
  s.ctrl_cost_weight = 0.5;
  s.health.can_be_unhealthy = true;
  s.health.height = {0.2, 1.0};
  s.health.require_finite = true;
  s.health.inclusive = true;
  s.context_features = {kappa_feature()};
  return s;
}

TaskSpec humanoid() {
  TaskSpec s;
  s.task = Task::humanoid;
  s.name = "humanoid";
  s.title = "Humanoid";
  s.description = "a three-dimensional humanoid walking forward";
  s.obs_dim = 376;
  // Per-body blocks include the world body (14 bodies), as Gymnasium v4.
  s.obs_layout = {{"qpos[2:]", 22}, {"qvel", 23},          {"cinert", 140},
                  {"cvel", 84},     {"qfrc_actuator", 23}, {"cfrc_ext", 84}};
  s.act_dim = 17;
  s.act_low = -0.4f;
  s.act_high = 0.4f;
  s.timestep = 0.003;
  s.frame_skip = 5;
  s.reset_noise_scale = 1e-2;
  s.forward_from = ForwardFrom::center_of_mass;
  s.forward_reward_weight = 1.25;
  s.healthy_reward = 5.0;
  s.ctrl_cost_weight = 0.1;
  s.health.can_be_unhealthy = true;
  s.health.height = {1.0, 2.0};
  s.context_features = {kappa_feature()};
  return s;
}

}  // namespace

ContextFeature kappa_feature() {
  return {"kappa",    "",           "scale of every body's mass and inertia",
          1.0,        {0.01, 10.0}, {0.75, 2.0},
          {0.5, 2.5}, {0.1, 5.0}};
}

std::vector<ContextFeature> cartpole_features() {
  return {
      scaled_feature("pole_mass", "kg", "mass of the pole", 0.1),
      scaled_feature("pole_length", "m", "half the length of the pole (Gymnasium's length)", 0.5),
      scaled_feature("cart_mass", "kg", "mass of the cart", 1.0),
  };
}

const std::vector<TaskSpec>& all_tasks() {
  static const std::vector<TaskSpec> tasks{cartpole(),    hopper(), walker2d(),
                                           halfcheetah(), ant(),    humanoid()};
  return tasks;
}

std::vector<std::string> task_names() {
  std::vector<std::string> names;
  for (const auto& t : all_tasks())
    names.push_back(t.name);
  return names;
}

const TaskSpec& task_spec(std::string_view name) {
  for (const auto& t : all_tasks()) {
    if (t.name == name)
      return t;
  }
  std::string known;
  for (const auto& n : task_names())
    known += (known.empty() ? "" : ", ") + n;
  std::string message = "unknown task '" + std::string(name) + "'; known tasks: " + known;
  const std::string guess = closest_match(name, task_names());
  if (!guess.empty())
    message += " (did you mean '" + guess + "'?)";
  throw Error(message);
}

const TaskSpec& task_spec(Task task) {
  for (const auto& t : all_tasks()) {
    if (t.task == task)
      return t;
  }
  throw Error("task_spec: unknown task enumerator");
}

}  // namespace bcpo::envs
