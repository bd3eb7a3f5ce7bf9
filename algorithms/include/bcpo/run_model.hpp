#pragma once
// The trained model of a run, in its folder: model/config.yaml (the resolved config the
// networks were built from, plugin folders made absolute), model/agent.state and, when the run
// has a trainable or stateful encoder, model/encoder.state. `bcpo eval` and `bcpo embed` read it.
// Each file is written to a temporary name, flushed and renamed, so a reader sees either the
// previous model or the new one, never half of one. A run with `train.snapshot_every` also
// keeps the model of every S-th step in snapshots/step_<S>/, with the same files.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/io.hpp"  // write_file_atomically, used with the model files
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"

namespace bcpo {

// Writes a model folder (run_dir/model, or a snapshot's folder).
void save_model_folder(const std::filesystem::path& dir, const ConfigNode& resolved,
                       const Agent& agent, const Encoder* encoder);
void save_run_model(const std::filesystem::path& run_dir, const ConfigNode& resolved,
                    const Agent& agent, const Encoder* encoder);
// run_dir/snapshots/step_<step>.
std::filesystem::path snapshot_folder(const std::filesystem::path& run_dir, std::int64_t step);
// The steps of the run's snapshots, in order (complete ones: config.yaml written last).
std::vector<std::int64_t> snapshot_steps(const std::filesystem::path& run_dir);

struct RunModel {
  ConfigNode config;
  std::unique_ptr<Registry> registry;
  RunComponents run;
};

// Rebuilds the run's components from model/config.yaml and loads their states; a missing
// folder, a missing or mismatched state file is a bcpo::Error naming the file and why. With a
// snapshot step, the model of that step instead (an error lists the steps the run has).
RunModel load_run_model(const std::filesystem::path& run_dir,
                        std::optional<std::int64_t> snapshot_step = std::nullopt);

}  // namespace bcpo
