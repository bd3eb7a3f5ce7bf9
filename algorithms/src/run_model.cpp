#include "bcpo/run_model.hpp"

#include <fstream>
#include <sstream>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

void save_run_model(const fs::path& run_dir, const ConfigNode& resolved, const Agent& agent,
                    const Encoder* encoder) {
  const fs::path dir = run_dir / "model";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw Error(dir.string() + ": cannot create: " + ec.message());
  // plugin_path entries are relative to the file that named them: made absolute, so the saved
  // config finds the same plugins from the run folder.
  const ConfigNode config = with_absolute_plugin_path(resolved);
  std::ostringstream agent_state, encoder_state;
  agent.save(agent_state);
  if (encoder != nullptr)
    encoder->save(encoder_state);
  // The config last: a folder whose config.yaml exists holds a complete model.
  write_file_atomically(dir / "agent.state", agent_state.str());
  if (encoder != nullptr)
    write_file_atomically(dir / "encoder.state", encoder_state.str());
  write_file_atomically(dir / "config.yaml", to_yaml(config));
}

namespace {
template <class T>
void load_state(T& component, const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw Error(file.string() + ": missing (the run did not finish writing its model?)");
  try {
    component.load(in);
  } catch (const std::exception& e) {
    throw Error(file.string() + ": " + e.what());
  }
}
}  // namespace

RunModel load_run_model(const fs::path& run_dir) {
  const fs::path dir = run_dir / "model";
  const fs::path config_file = dir / "config.yaml";
  if (!fs::exists(config_file)) {
    throw Error(run_dir.string() + ": no trained model (" + config_file.string() +
                " is missing); is this a run folder of a finished `bcpo train`?");
  }
  RunModel model;
  model.config = load_run_config(config_file, {});
  model.registry =
      std::make_unique<Registry>(Registry::default_search_path(config_plugin_path(model.config)));
  model.run = resolve_run(model.config, *model.registry);
  if (!model.run.agent)
    throw Error(config_file.string() + ": the config has no agent section");
  load_state(*model.run.agent, dir / "agent.state");
  if (model.run.encoder) {
    const fs::path encoder_file = dir / "encoder.state";
    load_state(*model.run.encoder, encoder_file);
  }
  return model;
}

}  // namespace bcpo
