#pragma once
// The trained model of a run, in its folder: model/config.yaml (the resolved config the
// networks were built from, plugin folders made absolute), model/agent.state and, when the run
// has a trainable or stateful encoder, model/encoder.state. `bcpo eval` and `bcpo embed` read it.
// Each file is written to a temporary name, flushed and renamed, so a reader sees either the
// previous model or the new one, never half of one.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/io.hpp"  // write_file_atomically, used with the model files
#include "bcpo/registry.hpp"
#include "bcpo/run_config.hpp"

namespace bcpo {

void save_run_model(const std::filesystem::path& run_dir, const ConfigNode& resolved,
                    const Agent& agent, const Encoder* encoder);

struct RunModel {
  ConfigNode config;
  std::unique_ptr<Registry> registry;
  RunComponents run;
};

// Rebuilds the run's components from model/config.yaml and loads their states; a missing
// folder, a missing or mismatched state file is a bcpo::Error naming the file and why.
RunModel load_run_model(const std::filesystem::path& run_dir);

}  // namespace bcpo
