#pragma once
// The progress of a training run as it goes: a line every train.log_every_seconds, or a caller's
// report (bcpo train's live line) at its own interval.
#include <cstdint>
#include <functional>
#include <string>

namespace bcpo {

// What a progress report carries (rates over the interval since the previous report).
struct TrainProgress {
  std::int64_t step = 0, total_steps = 0, episodes = 0;
  double elapsed_seconds = 0, steps_per_second = 0, updates_per_second = 0, eta_seconds = 0;
  double last_return = 0;  // of the last complete episode (NaN before the first)
  double mi_estimate = 0;  // NaN without a trainable encoder
  double fano_bound = 0;
  double beta = 0;
};

// One line: steps, percent, rates, ETA, the last return and the I(C;Z) estimate.
std::string format_progress(const TrainProgress& progress);
// "1h02m", "3m05s", "42s".
std::string format_duration(double seconds);

class ProgressReporter {
 public:
  using Line = std::function<void(const std::string&)>;
  using Report = std::function<void(const TrainProgress&)>;

  // Lines to `log` (may be empty: quiet) every `log_every_seconds`.
  ProgressReporter(Line log, double log_every_seconds);
  // Reports to `report` every `interval_seconds` instead of lines (and once at the end).
  void set_report(Report report, double interval_seconds);
  bool has_report() const { return static_cast<bool>(report_); }

  // Whether a report is due at wall time `now` (seconds into the run).
  bool due(double now) const;
  // Fills in the rates since the previous report and the ETA (from the whole run's average
  // rate: steadier than the last interval's), then reports.
  void report(TrainProgress progress, std::int64_t updates);
  // A resumed run: the next report's rates start from here.
  void restart(double now, std::int64_t step, std::int64_t updates);

 private:
  Line log_;
  double log_every_seconds_;
  Report report_;
  double report_interval_ = 0;
  double last_time_ = 0;
  std::int64_t last_step_ = 0, last_updates_ = 0;
};

}  // namespace bcpo
