#pragma once
// `bcpo train` as a function, for the commands that run a training in-process (grid tasks).
#include <string>
#include <vector>

namespace bcpo::cli {

struct TrainArgs {
  std::string file;  // config file ("" for the embedded default)
  std::vector<std::string> overrides;
  std::string out;
  std::string resume;  // a run folder to continue from its checkpoint
  bool overwrite = false;
  bool quiet = false;
};

// Runs it; returns the exit code (0 done, 128 + signal when stopped by SIGINT/SIGTERM after its
// checkpoint). Errors are thrown, as for the command.
int train(const TrainArgs& args);

}  // namespace bcpo::cli
