#pragma once
// A run's TensorBoard log as tests compare it: every scalar of its event files in order, without
// wall times and steps/s (which differ between two runs of the same config).
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "bcpo/tensorboard_events.hpp"

namespace bcpo::test {

struct TensorBoardPoint {
  std::string tag;
  std::int64_t step;
  float value;
  bool operator==(const TensorBoardPoint&) const = default;
};

// The scalars of <run>/tb/'s event files (in file-name order), perf/steps_per_second only
// `with_timing`, and the whole-record check of each file in `stops` (empty strings when every
// file ends on a record boundary).
inline std::vector<TensorBoardPoint> tensorboard_points(const std::filesystem::path& run_dir,
                                                        std::vector<std::string>* stops = nullptr,
                                                        bool with_timing = false) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(run_dir / "tb"))
    files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  std::vector<TensorBoardPoint> points;
  for (const auto& file : files) {
    const tensorboard::EventFile contents = tensorboard::read_event_file(file);
    if (stops)
      stops->push_back(contents.stop);
    for (const auto& event : contents.events) {
      for (const auto& v : event.values) {
        if (v.has_scalar && (with_timing || v.tag != "perf/steps_per_second"))
          points.push_back({v.tag, event.step, v.scalar});
      }
    }
  }
  return points;
}

}  // namespace bcpo::test
