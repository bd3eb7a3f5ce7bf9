#pragma once
// The config keys every physics backend accepts for the six tasks, and their resolution against
// a task's defaults. A backend's schema starts from task_config_schema() and may add its own
// keys; read_task_params() then checks the keys that only some tasks have (healthy_reward for
// halfcheetah is an error, not silently ignored).
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/envs/task_spec.hpp"

namespace bcpo::envs {

// The values of one Env: the task's defaults with the config's overrides.
struct TaskParams {
  int max_steps = 1000;
  bool terminate_when_unhealthy = true;
  double reset_noise_scale = 0.0;
  double forward_reward_weight = 0.0;
  double healthy_reward = 0.0;    // 0 where the task has none
  double ctrl_cost_weight = 0.0;  // 0 where the task has none
};

TaskParams default_params(const TaskSpec& spec);

// Keys: task (required, one of the six), max_steps, terminate_when_unhealthy, reset_noise_scale,
// forward_reward_weight, ctrl_cost_weight, healthy_reward. Only terminate_when_unhealthy has a
// schema default (true); the others default to the task's own values.
ConfigSchema task_config_schema();

// task_config_schema() with `task` limited to `tasks`, for a backend that simulates only some.
ConfigSchema task_config_schema(const std::vector<std::string>& tasks);

// The task a validated section names (cfg.fail on a missing or unknown one).
const TaskSpec& read_task(const ConfigSection& cfg);
// The same, and cfg.fail naming `backend` and the tasks it simulates when the task is not one
// of `tasks`.
const TaskSpec& read_task(const ConfigSection& cfg, const std::vector<std::string>& tasks,
                          const std::string& backend);
// "cartpole, hopper, ..."
std::string task_list(const std::vector<std::string>& tasks);
// The task's defaults overridden by the section. A key the task has no use for (healthy_reward,
// forward_reward_weight or ctrl_cost_weight where the task has no such term,
// terminate_when_unhealthy: false for a task that cannot be unhealthy) fails with the key's
// location. The factory may get a section nobody validated, so ranges are checked again.
TaskParams read_task_params(const TaskSpec& spec, const ConfigSection& cfg);

}  // namespace bcpo::envs
