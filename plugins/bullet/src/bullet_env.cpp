// The Bullet env: CoordinateEnv over a BulletWorld, and the plugin's config keys.
#include "bullet_env.hpp"

#include <algorithm>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::bullet {

const std::vector<std::string>& supported_tasks() {
  static const std::vector<std::string> tasks{"cartpole",    "hopper", "walker2d",
                                              "halfcheetah", "ant",    "humanoid"};
  return tasks;
}

namespace {

const envs::TaskSpec& checked(const envs::TaskSpec& spec, const WorldOptions& options) {
  const auto& tasks = supported_tasks();
  if (std::find(tasks.begin(), tasks.end(), spec.name) == tasks.end())
    throw Error("bullet: task '" + spec.name + "' is not simulated by this backend");
  if (options.solver_iterations < 1)
    throw Error("bullet/" + spec.name + ": solver_iterations must be >= 1");
  if (!(options.friction_cfm >= 0))
    throw Error("bullet/" + spec.name + ": friction_cfm must be >= 0");
  return spec;
}

}  // namespace

BulletEnv::BulletEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
                     const WorldOptions& options, bool raw_physics)
    : CoordinateEnv(
          "bullet", checked(spec, options), params,
          [options](const envs::TaskModel& model) {
            return std::make_unique<BulletWorld>(model, options);
          },
          raw_physics) {}

ConfigSchema config_schema() {
  ConfigSchema schema = envs::task_config_schema(supported_tasks());
  schema
      .integer("solver_iterations", 50,
               "iterations of Bullet's constraint solver (contacts, joint limits) per physics "
               "step")
      .at_least(1)
      .at_most(10000);
  schema
      .number("friction_cfm", 1e-2,
              "constraint force mixing of friction: > 0 lets friction creep under a lasting "
              "load as MuJoCo's soft friction does (0: Bullet's rigid friction)")
      .at_least(0)
      .at_most(10);
  schema.boolean("raw_physics", false,
                 "benchmarking only: step() runs plain physics steps (torques and "
                 "stepSimulation) with no observation, reward or termination (bcpo bench env)");
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const envs::TaskSpec& spec = envs::read_task(cfg, supported_tasks(), "bullet");
  const envs::TaskParams params = envs::read_task_params(spec, cfg);
  WorldOptions options;
  if (cfg.has("solver_iterations")) {
    const auto n = cfg.integer("solver_iterations");
    if (n < 1 || n > 10000)
      cfg.fail("solver_iterations", "must be an integer in [1, 10000], got " + std::to_string(n));
    options.solver_iterations = static_cast<int>(n);
  }
  if (cfg.has("friction_cfm")) {
    const double v = cfg.number("friction_cfm");
    if (!(v >= 0 && v <= 10))
      cfg.fail("friction_cfm", "must be a number in [0, 10]");
    options.friction_cfm = v;
  }
  const bool raw = cfg.has("raw_physics") && cfg.boolean("raw_physics");
  return std::make_unique<BulletEnv>(spec, params, options, raw);
}

}  // namespace bcpo::bullet
