// Config keys shared by every physics backend's tasks.
#include "bcpo/envs/task_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace bcpo::envs {

TaskParams default_params(const TaskSpec& spec) {
  TaskParams p;
  p.max_steps = spec.max_steps;
  p.terminate_when_unhealthy = true;
  p.reset_noise_scale = spec.reset_noise_scale;
  p.forward_reward_weight = spec.forward_reward_weight;
  p.healthy_reward = spec.healthy_reward.value_or(0.0);
  p.ctrl_cost_weight = spec.ctrl_cost_weight.value_or(0.0);
  return p;
}

ConfigSchema task_config_schema() {
  ConfigSchema schema;
  schema.optional("task", ParamType::string, "which task to simulate")
      .one_of(task_names())
      .make_required();
  // No defaults for the task-dependent keys: absent means the task's own value.
  schema
      .optional("max_steps", ParamType::integer,
                "steps before an episode is truncated (default: 1000, cartpole 500)")
      .at_least(1)
      .at_most(std::numeric_limits<int>::max());
  schema.boolean("terminate_when_unhealthy", true,
                 "end the episode (terminated) once the robot is unhealthy");
  schema
      .optional("reset_noise_scale", ParamType::number,
                "scale s of the reset noise (default: the task's, e.g. 5e-3 hopper, 0.1 ant)")
      .at_least(0);
  schema.optional("forward_reward_weight", ParamType::number,
                  "weight of the forward velocity in the reward (default: the task's; not "
                  "cartpole)");
  schema
      .optional("ctrl_cost_weight", ParamType::number,
                "weight of sum(a^2) subtracted from the reward (default: the task's; not "
                "cartpole)")
      .at_least(0);
  schema.optional("healthy_reward", ParamType::number,
                  "reward per step while healthy (default: the task's; hopper, walker2d, ant, "
                  "humanoid only)");
  return schema;
}

ConfigSchema task_config_schema(const std::vector<std::string>& tasks) {
  ConfigSchema schema;
  const ConfigSchema shared = task_config_schema();
  for (const ParamSpec& p : shared.params()) {
    ParamSpec& mine = schema.optional(p.key, p.type, p.description);
    mine = p;
    if (p.key == "task")
      mine.choices = tasks;
  }
  return schema;
}

std::string task_list(const std::vector<std::string>& tasks) {
  std::string list;
  for (const auto& t : tasks)
    list += (list.empty() ? "" : ", ") + t;
  return list;
}

const TaskSpec& read_task(const ConfigSection& cfg, const std::vector<std::string>& tasks,
                          const std::string& backend) {
  const TaskSpec& spec = read_task(cfg);
  if (std::find(tasks.begin(), tasks.end(), spec.name) == tasks.end()) {
    cfg.fail("task", "the " + backend + " backend does not simulate '" + spec.name +
                         "'; it simulates: " + task_list(tasks));
  }
  return spec;
}

const TaskSpec& read_task(const ConfigSection& cfg) {
  if (!cfg.has("task"))
    cfg.fail(
        "task", "is required: one of " + [] {
          std::string known;
          for (const auto& n : task_names())
            known += (known.empty() ? "" : ", ") + n;
          return known;
        }());
  const std::string name = cfg.string("task");
  for (const auto& t : all_tasks()) {
    if (t.name == name)
      return t;
  }
  std::string known;
  for (const auto& n : task_names())
    known += (known.empty() ? "" : ", ") + n;
  cfg.fail("task", "unknown task '" + name + "'; expected one of: " + known);
}

TaskParams read_task_params(const TaskSpec& spec, const ConfigSection& cfg) {
  TaskParams p = default_params(spec);
  if (cfg.has("max_steps")) {
    const std::int64_t n = cfg.integer("max_steps");
    if (n < 1 || n > std::numeric_limits<int>::max())
      cfg.fail("max_steps", "must be an integer >= 1, got " + std::to_string(n));
    p.max_steps = static_cast<int>(n);
  }
  if (cfg.has("terminate_when_unhealthy")) {
    p.terminate_when_unhealthy = cfg.boolean("terminate_when_unhealthy");
    if (!p.terminate_when_unhealthy && !spec.health.can_be_unhealthy) {
      cfg.fail("terminate_when_unhealthy",
               spec.cartpole ? "cartpole always terminates past its thresholds"
                             : spec.name + " has no unhealthy states and never terminates");
    }
  }
  const auto finite = [&](const char* key) {
    const double v = cfg.number(key);
    if (!std::isfinite(v))
      cfg.fail(key, "must be a finite number");
    return v;
  };
  if (cfg.has("reset_noise_scale")) {
    p.reset_noise_scale = finite("reset_noise_scale");
    if (p.reset_noise_scale < 0)
      cfg.fail("reset_noise_scale", "must be >= 0");
  }
  if (cfg.has("forward_reward_weight")) {
    if (spec.forward_from == ForwardFrom::none)
      cfg.fail("forward_reward_weight", spec.name + " has no forward reward (+1 per step)");
    p.forward_reward_weight = finite("forward_reward_weight");
  }
  if (cfg.has("ctrl_cost_weight")) {
    if (!spec.ctrl_cost_weight)
      cfg.fail("ctrl_cost_weight", spec.name + " has no control cost");
    p.ctrl_cost_weight = finite("ctrl_cost_weight");
    if (p.ctrl_cost_weight < 0)
      cfg.fail("ctrl_cost_weight", "must be >= 0");
  }
  if (cfg.has("healthy_reward")) {
    if (!spec.healthy_reward)
      cfg.fail("healthy_reward", spec.name + " has no healthy reward");
    p.healthy_reward = finite("healthy_reward");
  }
  return p;
}

}  // namespace bcpo::envs
