#pragma once
// A run's folder: where it goes, what may already be in it, and its one writer.
#include <filesystem>
#include <optional>

#include "bcpo/config.hpp"

namespace bcpo {

// runs/<name>/seed<seed> (or `out` when given); refuses a folder that already holds a run (its
// metrics, config, summary or checkpoint, an interrupted one included) unless `overwrite`, and a
// folder holding files that are not a run's.
std::filesystem::path prepare_run_dir(const ConfigNode& resolved,
                                      const std::optional<std::filesystem::path>& out,
                                      bool overwrite);

// The checkpoint file of a run folder.
inline std::filesystem::path checkpoint_path(const std::filesystem::path& run_dir) {
  return run_dir / "checkpoint.bcpo";
}

// The one writer of a run folder: an exclusive lock on <dir>/.bcpo.lock (which holds the
// writer's pid) for as long as this object lives. A second writer (a training, a resume) gets
// an Error naming the holder's pid instead of interleaving its files with the first's.
class RunDirLock {
 public:
  explicit RunDirLock(const std::filesystem::path& dir);
  ~RunDirLock();
  RunDirLock(const RunDirLock&) = delete;
  RunDirLock& operator=(const RunDirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace bcpo
