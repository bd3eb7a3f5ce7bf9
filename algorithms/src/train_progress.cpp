#include "bcpo/train_progress.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

namespace bcpo {

std::string format_duration(double seconds) {
  const auto s = static_cast<long long>(std::max(0.0, seconds) + 0.5);
  if (s >= 3600)
    return fmt::format("{}h{:02d}m", s / 3600, static_cast<int>((s % 3600) / 60));
  if (s >= 60)
    return fmt::format("{}m{:02d}s", s / 60, static_cast<int>(s % 60));
  return fmt::format("{}s", s);
}

std::string format_progress(const TrainProgress& p) {
  std::string line =
      fmt::format("step {}/{} ({:.0f}%): {:.0f} steps/s, {:.0f} updates/s", p.step, p.total_steps,
                  100.0 * p.step / p.total_steps, p.steps_per_second, p.updates_per_second);
  if (p.step < p.total_steps)
    line += ", ETA " + format_duration(p.eta_seconds);
  line += fmt::format(", {} episodes", p.episodes);
  if (std::isfinite(p.last_return))
    line += fmt::format(", return {:.1f}", p.last_return);
  if (std::isfinite(p.mi_estimate))
    line += fmt::format(", I(C;Z) {:.2f} / Fano {:.2f} nats", p.mi_estimate, p.fano_bound);
  return line;
}

ProgressReporter::ProgressReporter(Line log, double log_every_seconds)
    : log_(std::move(log)), log_every_seconds_(log_every_seconds) {}

void ProgressReporter::set_report(Report report, double interval_seconds) {
  report_ = std::move(report);
  report_interval_ = interval_seconds;
}

bool ProgressReporter::due(double now) const {
  const double interval = report_ ? report_interval_ : log_every_seconds_;
  return (report_ || log_) && now - last_time_ >= interval;
}

void ProgressReporter::report(TrainProgress p, std::int64_t updates) {
  const double now = p.elapsed_seconds;
  const double interval = now - last_time_;
  if (interval > 0) {
    p.steps_per_second = static_cast<double>(p.step - last_step_) / interval;
    p.updates_per_second = static_cast<double>(updates - last_updates_) / interval;
  }
  const double average = now > 0 ? static_cast<double>(p.step) / now : 0.0;
  p.eta_seconds = average > 0 ? static_cast<double>(p.total_steps - p.step) / average : 0.0;
  restart(now, p.step, updates);
  if (report_)
    report_(p);
  else if (log_)
    log_(format_progress(p));
}

void ProgressReporter::restart(double now, std::int64_t step, std::int64_t updates) {
  last_time_ = now;
  last_step_ = step;
  last_updates_ = updates;
}

}  // namespace bcpo
