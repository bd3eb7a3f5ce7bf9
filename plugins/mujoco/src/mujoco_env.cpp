// The MuJoCo env: CoordinateEnv over a MujocoWorld, and the plugin's config keys.
#include "mujoco_env.hpp"

namespace bcpo::mujoco {

MujocoEnv::MujocoEnv(const envs::TaskSpec& spec, const envs::TaskParams& params, bool raw_physics)
    : CoordinateEnv(
          "mujoco", spec, params,
          // Called once: MujocoWorld::set_context changes the compiled model in place.
          [spec = &spec](const envs::TaskModel& model) {
            return std::make_unique<MujocoWorld>(*spec, model);
          },
          raw_physics) {}

ConfigSchema config_schema() {
  ConfigSchema schema = envs::task_config_schema();
  schema.boolean("raw_physics", false,
                 "benchmarking only: step() runs plain mj_step calls on the model, with no "
                 "observation, reward or termination (bcpo bench env)");
  return schema;
}

std::unique_ptr<Env> make_env(const ConfigSection& cfg) {
  const envs::TaskSpec& spec = envs::read_task(cfg);
  const envs::TaskParams params = envs::read_task_params(spec, cfg);
  const bool raw = cfg.has("raw_physics") && cfg.boolean("raw_physics");
  return std::make_unique<MujocoEnv>(spec, params, raw);
}

}  // namespace bcpo::mujoco
