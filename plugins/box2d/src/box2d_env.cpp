// The Box2D env: CoordinateEnv over a Box2dWorld, and the plugin's config keys.
#include "box2d_env.hpp"

#include <algorithm>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::box2d {

const std::vector<std::string>& supported_tasks() {
  static const std::vector<std::string> tasks{"cartpole", "hopper", "walker2d", "halfcheetah"};
  return tasks;
}

namespace {

const envs::TaskSpec& checked(const envs::TaskSpec& spec, const WorldOptions& options) {
  const auto& tasks = supported_tasks();
  if (std::find(tasks.begin(), tasks.end(), spec.name) == tasks.end()) {
    throw Error("box2d: task '" + spec.name +
                "' is not planar; box2d simulates: " + envs::task_list(supported_tasks()));
  }
  if (options.velocity_iterations < 1 || options.position_iterations < 1)
    throw Error("box2d/" + spec.name + ": solver iterations must be >= 1");
  return spec;
}

}  // namespace

Box2dEnv::Box2dEnv(const envs::TaskSpec& spec, const envs::TaskParams& params,
                   const WorldOptions& options, bool raw_physics)
    : CoordinateEnv(
          "box2d", checked(spec, options), params,
          [options](const envs::TaskModel& model) {
            return std::make_unique<Box2dWorld>(model, options);
          },
          raw_physics) {}

ConfigSchema config_schema() {
  ConfigSchema schema = envs::task_config_schema(supported_tasks());
  schema
      .integer("velocity_iterations", 10,
               "Box2D's velocity-solver iterations per physics step (contacts, joints, limits)")
      .at_least(1)
      .at_most(10000);
  schema
      .integer("position_iterations", 10,
               "Box2D's position-solver iterations per physics step (drift of joints, contacts)")
      .at_least(1)
      .at_most(10000);
  schema.boolean("raw_physics", false,
                 "benchmarking only: step() runs plain physics steps (torques and b2World::Step) "
                 "with no observation, reward or termination (bcpo bench env)");
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const envs::TaskSpec& spec = envs::read_task(cfg, supported_tasks(), "box2d");
  const envs::TaskParams params = envs::read_task_params(spec, cfg);
  WorldOptions options;
  for (const char* key : {"velocity_iterations", "position_iterations"}) {
    if (!cfg.has(key))
      continue;
    const auto n = cfg.integer(key);
    if (n < 1 || n > 10000)
      cfg.fail(key, "must be an integer in [1, 10000], got " + std::to_string(n));
    (std::string(key) == "velocity_iterations" ? options.velocity_iterations
                                               : options.position_iterations) = static_cast<int>(n);
  }
  const bool raw = cfg.has("raw_physics") && cfg.boolean("raw_physics");
  return std::make_unique<Box2dEnv>(spec, params, options, raw);
}

}  // namespace bcpo::box2d
