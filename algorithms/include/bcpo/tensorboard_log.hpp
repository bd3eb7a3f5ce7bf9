#pragma once
// A run's TensorBoard log (train.tensorboard): <run>/tb/events.out.tfevents.<unix time>.<host>.
//  - every numeric column of metrics.csv as a scalar by environment step, as its rows are
//    written, under a tag that groups it (tensorboard_tag below);
//  - each periodic evaluation (eval/return), and at the end the final and grid evaluations
//    (eval/final_return, eval/in_dist_return, eval/ood_return, the grid as a text table);
//  - the HParams dashboard's session: the resolved config's scalars when the run starts (its
//    group: the config without its seed, so that a grid cell's seeds aggregate), the config as
//    text and the session's end when the run ends.
// Flushed every `flush_every_seconds`, at checkpoints and at the end. A checkpoint records the
// file and its size; a resumed run cuts the file back to that size and appends, so that no step
// is written twice and the file equals an uninterrupted run's but for wall times. A write that
// fails (an unwritable folder, a full disk) warns once and turns the log off: the run goes on.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/metrics_log.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/tensorboard_events.hpp"

namespace bcpo {

struct GridSummary;
class ContextSpace;

// The tag of a metrics.csv column: train/ (episode, return, length), context/<feature>,
// perf/steps_per_second, agent/ (updates and the agent's metrics), bcpo/ (beta, window),
// encoder/ (ib_loss, ib_kl, mi_estimate, fano_bound, mi_heldout) and encoder_update/ (the
// encoder's own metrics, metrics.csv's encoder_<name>). Empty for `step`, the x axis.
std::string tensorboard_tag(const std::string& column, bool agent_metric);

// The folder of a run's event files.
std::filesystem::path tensorboard_folder(const std::filesystem::path& run_dir);

// The HParams dashboard's hyperparameters of a resolved config: each scalar under its dotted
// path (agent.lr, env.name), numbers and booleans typed, lists as their YAML text.
std::vector<tensorboard::HParam> config_hparams(const ConfigNode& resolved);

class TensorBoardLog {
 public:
  // enabled false: every call does nothing. `warn` receives the one warning of a failure.
  TensorBoardLog(std::filesystem::path run_dir, bool enabled, double flush_every_seconds,
                 std::function<void(const std::string&)> warn);
  ~TensorBoardLog();

  bool active() const { return writer_ != nullptr; }
  // A fresh run: removes tb/ of a run this one replaces, opens a new file, records the session.
  void start(const ConfigNode& resolved);
  // A resumed run: the checkpoint's file cut back to its size then (load() read it), or a new
  // file when the checkpoint had none.
  void resume();

  // A metrics.csv row as written (MetricsLog's row listener).
  void add_row(const MetricsHeader& header, const MetricsRow& row);
  void add_evaluation(std::int64_t step, double mean_return);
  void finish(std::int64_t step, double final_return, const GridSummary* grid,
              const ContextSpace& space, const std::string& config_yaml);
  // Flushes when flush_every_seconds have passed since the last flush (`now`: run seconds).
  void maybe_flush(double now);

  // The checkpoint's part: the file's name and its size once flushed.
  void save(nn::ArchiveWriter& out);
  void load(const nn::ArchiveReader& in);

 private:
  void open(const std::filesystem::path& file);
  void flush();
  void scalar(const std::string& tag, std::int64_t step, double value);
  // Warns once and drops the writer.
  void fail(const std::string& what);

  std::filesystem::path run_dir_;
  bool enabled_;
  double flush_every_seconds_;
  std::function<void(const std::string&)> warn_;
  std::unique_ptr<tensorboard::EventFileWriter> writer_;
  double last_flush_ = 0;
  // The columns' tags, made once from the header (the columns never change after it).
  std::vector<std::string> base_tags_, agent_tags_, encoder_tags_;
  bool tags_ready_ = false;
  // From the checkpoint: its file (relative to tb/) and size.
  std::string checkpoint_file_;
  std::uintmax_t checkpoint_bytes_ = 0;
};

}  // namespace bcpo
