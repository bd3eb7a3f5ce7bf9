// bcpo bench tensorboard [--scalars N] [--run RUN_DIR]: the cost of the TensorBoard log. Times
// the event writer on N scalars under metrics.csv's tags, or, with --run, replays every scalar
// of a finished run's event files (the same tags, steps and values) and sets that time against
// the run's wall time: the share of a run the log costs, without a second run beside it.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bcpo/error.hpp"
#include "bcpo/tensorboard_events.hpp"
#include "bcpo/tensorboard_log.hpp"
#include "bench_output.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

struct Point {
  std::string tag;
  std::int64_t step;
  float value;
};

// Seconds to write `points` into a fresh file and flush it.
double time_writes(const std::vector<Point>& points, const fs::path& file) {
  std::error_code ec;
  fs::remove(file, ec);
  tensorboard::EventFileWriter writer(file);
  const auto start = std::chrono::steady_clock::now();
  for (const Point& p : points)
    writer.scalar(p.tag, p.step, p.value, 1.0e9);
  writer.flush();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Every scalar of the run's event files, and the span of their wall times.
std::vector<Point> run_points(const fs::path& run_dir, double& wall_span) {
  const fs::path folder = tensorboard_folder(run_dir);
  if (!fs::is_directory(folder))
    throw Error(folder.string() + ": no TensorBoard log (a run with train.tensorboard: true)");
  std::vector<Point> points;
  double first = 0, last = 0;
  for (const auto& entry : fs::directory_iterator(folder)) {
    for (const auto& event : tensorboard::read_event_file(entry.path()).events) {
      if (!event.file_version.empty())
        continue;
      first = first == 0 ? event.wall_time : std::min(first, event.wall_time);
      last = std::max(last, event.wall_time);
      for (const auto& v : event.values) {
        if (v.has_scalar)
          points.push_back({v.tag, event.step, v.scalar});
      }
    }
  }
  wall_span = last - first;
  return points;
}

std::vector<Point> synthetic_points(int count) {
  const std::vector<std::string> tags{
      "train/return",       "train/length",       "context/kappa", "perf/steps_per_second",
      "agent/critic_loss",  "agent/actor_loss",   "agent/alpha",   "encoder/mi_estimate",
      "encoder/fano_bound", "encoder_update/loss"};
  std::vector<Point> points;
  for (int i = 0; i < count; ++i)
    points.push_back({tags[i % tags.size()], i / static_cast<int>(tags.size()), 0.5f * i});
  return points;
}

const RegisterBench tensorboard_bench{
    "tensorboard",
    "TensorBoard event writer: ns per scalar, or a finished run's log replayed against its wall "
    "time",
    [](CLI::App& app) -> Action {
      auto scalars = std::make_shared<int>(100000);
      auto repeats = std::make_shared<int>(5);
      auto run = std::make_shared<std::string>();
      auto json = std::make_shared<bool>(false);
      app.add_option("--scalars", *scalars, "Scalars written per repeat (without --run)")
          ->check(positive());
      app.add_option("--repeats", *repeats, "Repeats (the median is reported)")->check(positive());
      app.add_option("--run", *run, "A finished run folder whose tb/ log is replayed");
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        if (!tensorboard::available())
          throw Error(tensorboard::kBuildHint);
        double wall_span = 0;
        const std::vector<Point> points =
            run->empty() ? synthetic_points(*scalars) : run_points(*run, wall_span);
        if (points.empty())
          throw Error(*run + ": its TensorBoard log holds no scalars");
        const fs::path file =
            fs::temp_directory_path() / ("bcpo_bench_tb." + std::to_string(::getpid()));
        std::vector<double> seconds;
        for (int r = 0; r < *repeats; ++r)
          seconds.push_back(time_writes(points, file));
        std::error_code ec;
        fs::remove(file, ec);
        std::sort(seconds.begin(), seconds.end());
        const double median = seconds[seconds.size() / 2];
        bench::Figures figures{{"scalars", static_cast<double>(points.size())},
                               {"ns_per_scalar", 1e9 * median / points.size()},
                               {"writer_seconds", median}};
        if (!run->empty()) {
          figures.emplace_back("run_wall_seconds", wall_span);
          figures.emplace_back("share_of_run", wall_span > 0 ? median / wall_span : 0.0);
        }
        print_figures(figures, *json);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
