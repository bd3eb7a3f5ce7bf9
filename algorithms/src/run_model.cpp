#include "bcpo/run_model.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>

#include "bcpo/error.hpp"
#include "bcpo/io.hpp"

namespace bcpo {

namespace fs = std::filesystem;

void save_model_folder(const fs::path& dir, const ConfigNode& resolved, const Agent& agent,
                       const Encoder* encoder) {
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

void save_run_model(const fs::path& run_dir, const ConfigNode& resolved, const Agent& agent,
                    const Encoder* encoder) {
  save_model_folder(run_dir / "model", resolved, agent, encoder);
}

fs::path snapshot_folder(const fs::path& run_dir, std::int64_t step) {
  return run_dir / "snapshots" / ("step_" + std::to_string(step));
}

std::vector<std::int64_t> snapshot_steps(const fs::path& run_dir) {
  std::vector<std::int64_t> steps;
  std::error_code ec;
  for (fs::directory_iterator it(run_dir / "snapshots", ec), last; !ec && it != last;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("step_", 0) != 0 || !fs::exists(it->path() / "config.yaml"))
      continue;
    std::int64_t step = -1;
    std::from_chars(name.data() + 5, name.data() + name.size(), step);
    if (step >= 0 && name == "step_" + std::to_string(step))  // the name snapshot_folder gives
      steps.push_back(step);
  }
  std::sort(steps.begin(), steps.end());
  return steps;
}

namespace {
template <class T>
void load_state(T& component, const fs::path& file) {
  if (const auto why = not_a_regular_file(file)) {
    throw Error(file.string() + ": " +
                (*why == "missing" ? "missing (the run did not finish writing its model?)"
                                   : "cannot read: " + *why));
  }
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw Error(file.string() + ": cannot open");
  try {
    component.load(in);
  } catch (const std::exception& e) {
    throw Error(file.string() + ": " + e.what());
  }
}
}  // namespace

RunModel load_run_model(const fs::path& run_dir, std::optional<std::int64_t> snapshot_step) {
  const fs::path dir = snapshot_step ? snapshot_folder(run_dir, *snapshot_step) : run_dir / "model";
  const fs::path config_file = dir / "config.yaml";
  if (snapshot_step && !fs::exists(config_file)) {
    std::string steps;
    for (std::int64_t s : snapshot_steps(run_dir))
      steps += (steps.empty() ? "" : ", ") + std::to_string(s);
    throw Error(run_dir.string() + ": no snapshot of step " + std::to_string(*snapshot_step) +
                " (" + config_file.string() + " is missing); " +
                (steps.empty() ? "the run has none (train.snapshot_every was 0)"
                               : "the run has steps " + steps));
  }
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
