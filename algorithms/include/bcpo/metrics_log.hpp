#pragma once
// metrics.csv, a row per training episode: step, episode, return, length, the context, steps/s,
// the agent's update count and metrics, then (once the encoder has updated) beta, the window,
// L_IB, its KL, the I(C;Z) estimate, the Fano bound and the encoder's own metrics.
//
// The header names the agent's and the encoder's metrics, known only after their first updates:
// rows wait in memory until then (and travel in checkpoints while they wait). A resumed run cuts
// the file back to its size at the checkpoint, so that no row is written twice.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "bcpo/nn/serialize.hpp"

namespace bcpo {

// A number as metrics.csv writes it (6 significant digits; nan, inf, -inf).
std::string format_metric(double value);

struct MetricsRow {
  std::vector<std::string> base, agent, encoder;
};

struct MetricsHeader {
  std::vector<std::string> context_features;  // written context_<name>
  std::vector<std::string> agent_metrics;
  std::vector<std::string> encoder_columns;  // empty: no encoder columns
};

class MetricsLog {
 public:
  explicit MetricsLog(std::filesystem::path file);

  // Called with each row as it is written to the file (the TensorBoard log's feed).
  using RowListener = std::function<void(const MetricsHeader&, const MetricsRow&)>;
  void set_row_listener(RowListener listener) { listener_ = std::move(listener); }

  // steps/s of a row at wall time `now` and step `step`, since the previous row.
  double row_rate(double now, std::int64_t step);
  void add(MetricsRow row);
  // Writes the waiting rows, the header first if it is not written yet, and then only when
  // `header_ready` (the metric names are known, or the run ends). Rows from before the first
  // update are padded to the header's columns. Throws when the write fails.
  void flush(const MetricsHeader& header, bool header_ready);

  // Cuts the file back to its size at the checkpoint that load() read.
  void truncate_to_checkpoint() const;
  void save(nn::ArchiveWriter& out) const;
  void load(const nn::ArchiveReader& in);

 private:
  std::filesystem::path file_;
  RowListener listener_;
  std::vector<MetricsRow> pending_;
  bool header_written_ = false;
  std::size_t header_encoder_columns_ = 0;
  double last_row_time_ = 0;
  std::int64_t last_row_step_ = 0;
  std::uintmax_t checkpoint_bytes_ = 0;  // the file's size at the checkpoint loaded
};

}  // namespace bcpo
