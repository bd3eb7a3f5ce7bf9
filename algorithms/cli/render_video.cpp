// Shared by bcpo render and bcpo env --render (render_video.hpp).
#include "render_video.hpp"

#include <chrono>
#include <cmath>
#include <map>
#include <memory>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/video.hpp"

namespace bcpo::cli {

void add_video_options(CLI::App& app, VideoOptions& o, const std::string& out_flag,
                       bool out_required) {
  auto* out = app.add_option(out_flag, o.out, "Video file: .mp4, .gif (palette) or .png (a strip)");
  if (out_required)
    out->required();
  app.add_option("--size", o.size, "Size of one tile, WxH pixels")->capture_default_str();
  app.add_option("--fps", o.fps, "Frames per second (the video plays in simulated time)")
      ->capture_default_str()
      ->check(CLI::Range(1, 120));
  app.add_option("--renderer", o.renderer, "Renderer plugin")->capture_default_str();
  app.add_flag("--no-shadows", o.no_shadows, "Draw without shadows (faster)");
}

std::pair<int, int> parse_size(const std::string& size) {
  const auto x = size.find('x');
  int w = 0, h = 0;
  try {
    if (x == std::string::npos)
      throw std::invalid_argument(size);
    std::size_t used_w = 0, used_h = 0;
    w = std::stoi(size.substr(0, x), &used_w);
    h = std::stoi(size.substr(x + 1), &used_h);
    if (used_w != x || used_h != size.size() - x - 1)
      throw std::invalid_argument(size);
  } catch (const std::exception&) {
    throw Error("--size " + size + ": expected WIDTHxHEIGHT in pixels, e.g. 320x240");
  }
  if (w < 16 || h < 16 || w > 4096 || h > 4096)
    throw Error("--size " + size + ": each side must be 16..4096 pixels");
  return {w, h};
}

int steps_per_frame(const EnvInfo& info, int fps) {
  if (!(info.dt > 0))
    return 1;
  return std::max(1, static_cast<int>(std::lround(1.0 / (fps * info.dt))));
}

std::shared_ptr<Renderer> make_renderer(const Registry& registry, const std::string& name,
                                        bool shadows, const std::string& task, int width,
                                        int height) {
  const Location where{"--renderer", 0, 0};
  ConfigNode section = ConfigNode::map(where);
  section.set("name", ConfigNode::scalar(name, where), where);
  section.set("shadows", ConfigNode::scalar(shadows ? "true" : "false", where), where);
  try {
    return registry.make_renderer(section, RendererArgs{task, width, height}, "render");
  } catch (const PluginError& e) {
    if (name != "mujoco" || registry.try_find(PluginKind::renderer, "mujoco") != nullptr)
      throw;
    throw PluginError(std::string(e.what()) +
                      " (the mujoco plugin has its renderer only when built with OSMesa's header: "
                      "install libosmesa6-dev, e.g. with scripts/install-deps.sh, and rebuild)");
  }
}

std::string write_video(const Registry& registry, const std::vector<Tile>& tiles, int columns,
                        const VideoOptions& o) {
  const auto [w, h] = parse_size(o.size);
  std::map<std::string, std::shared_ptr<Renderer>> renderers;
  auto renderer_for = [&](const std::string& task) -> Renderer& {
    auto& r = renderers[task];
    if (!r)
      r = make_renderer(registry, o.renderer, !o.no_shadows, task, w, h);
    return *r;
  };
  VideoLayout layout;
  layout.tile_width = w;
  layout.tile_height = h;
  layout.columns = columns;
  const int cols = std::clamp(columns, 1, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + cols - 1) / cols;
  std::unique_ptr<VideoWriter> writer;
  VideoStats stats;
  const auto start = std::chrono::steady_clock::now();
  try {
    writer = open_video(o.out, cols * w + (cols - 1) * layout.gap,
                        rows * h + (rows - 1) * layout.gap, o.fps);
    stats = write_tiled_video(tiles, layout, renderer_for, *writer);
  } catch (...) {
    rethrow_as_core_error();  // while the renderer plugins that may have thrown are loaded
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return fmt::format("video: {} ({}, {}x{}, {} frames, {:.1f} s at {} fps; drawn in {:.1f} s)",
                     o.out, writer->format(), stats.width, stats.height, stats.frames,
                     static_cast<double>(stats.frames) / o.fps, o.fps, seconds);
}

}  // namespace bcpo::cli
