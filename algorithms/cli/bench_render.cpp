// bcpo bench render [TASK] [--size WxH] [--frames N] [--repeats R] [--no-shadows] [--format F]:
// the cost of a video. Draws N states of an episode of zero actions (recorded once, as bcpo
// render records them) with the renderer plugin, and writes them through the video writer of
// format F: milliseconds per drawn frame and per written frame, medians over R repeats.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bcpo/episode_video.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/video.hpp"
#include "bench_output.hpp"
#include "command.hpp"
#include "output.hpp"
#include "render_video.hpp"

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

struct RenderBenchOptions {
  std::string task = "hopper";
  std::string backend = "mujoco";
  std::string size = "320x240";
  std::string format = "gif";
  int frames = 200;
  int repeats = 3;
  bool no_shadows = false;
  bool json = false;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int run_render_bench(const RenderBenchOptions& o) {
  const auto [w, h] = parse_size(o.size);
  const Registry registry(Registry::default_search_path());
  ConfigNode env_section = task_env_section(o.task, o.backend);
  const std::shared_ptr<Env> env = registry.make_env(env_section);
  // The states: an episode of zero actions, restarted when it ends, one state per step.
  Tile tile;
  TileRecorder recorder(tile, *env, 1, 0);
  env->seed(0);
  Eigen::VectorXf obs;
  StepResult result;
  const std::vector<float> zero(env->info().action_space.dim(), 0.0f);
  env->reset(obs);
  EpisodeObserver observe = recorder.observer(0);
  observe(0, 0.0, nullptr);
  for (int step = 1; static_cast<int>(tile.states.size()) < o.frames; ++step) {
    env->step(zero, result);
    observe(step, 0.0, &result);
    if (result.done()) {
      env->reset(obs);
      observe(0, 0.0, nullptr);
      step = 0;
    }
  }
  tile.states.resize(static_cast<std::size_t>(o.frames));

  const auto renderer = make_renderer(registry, "mujoco", !o.no_shadows, o.task, w, h);
  std::vector<double> draw_ms, video_ms;
  std::vector<Image> images(static_cast<std::size_t>(o.frames));
  const fs::path file = fs::temp_directory_path() /
                        ("bcpo_bench_render_" + std::to_string(::getpid()) + "." + o.format);
  for (int r = 0; r < o.repeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    for (std::size_t f = 0; f < tile.states.size(); ++f)
      renderer->draw(tile.states[f].context, tile.states[f].qpos, {}, images[f]);
    draw_ms.push_back(
        1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
        o.frames);
    auto writer = open_video(file, w, h, 30);
    start = std::chrono::steady_clock::now();
    for (const Image& image : images)
      writer->add(image);
    writer->finish();
    video_ms.push_back(
        1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
        o.frames);
  }
  const auto bytes = static_cast<double>(fs::file_size(file));
  std::error_code ec;
  fs::remove(file, ec);
  print_figures({{"frames", static_cast<double>(o.frames)},
                 {"width", static_cast<double>(w)},
                 {"height", static_cast<double>(h)},
                 {"draw_ms_per_frame", median(draw_ms)},
                 {"write_ms_per_frame", median(video_ms)},
                 {"frames_per_second", 1e3 / (median(draw_ms) + median(video_ms))},
                 {"bytes_per_frame", bytes / o.frames}},
                o.json);
  return 0;
}

const RegisterBench render_bench{
    "render", "Renderer and video writer: milliseconds per drawn and per written frame of a task",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<RenderBenchOptions>();
      app.add_option("task", o->task, "Task")->capture_default_str();
      app.add_option("--backend", o->backend, "Engine that makes the states")
          ->capture_default_str();
      app.add_option("--size", o->size, "Picture size WxH")->capture_default_str();
      app.add_option("--format", o->format, "Video format written: gif, png or mp4")
          ->capture_default_str()
          ->check(CLI::IsMember({"gif", "png", "mp4"}));
      app.add_option("--frames", o->frames, "Frames per repeat")->check(positive());
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(positive());
      app.add_flag("--no-shadows", o->no_shadows, "Draw without shadows");
      app.add_flag("--json", o->json, "Print JSON");
      return [o] { return run_render_bench(*o); };
    }};

}  // namespace
}  // namespace bcpo::cli
