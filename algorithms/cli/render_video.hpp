#pragma once
// What bcpo render and bcpo env --render share: the picture size option, the renderer plugin,
// and writing recorded tiles to a video file with a line saying what was written.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcpo/episode_video.hpp"
#include "bcpo/registry.hpp"

namespace bcpo::cli {

struct VideoOptions {
  std::string out;
  std::string size = "320x240";  // of one tile
  int fps = 30;
  std::string renderer = "mujoco";
  bool no_shadows = false;
};

// Declares `out_flag` (--out, or bcpo env's --render), --size, --fps, --renderer, --no-shadows.
void add_video_options(CLI::App& app, VideoOptions& o, const std::string& out_flag,
                       bool out_required);

// "WxH" -> (W, H); a bcpo::Error naming --size otherwise.
std::pair<int, int> parse_size(const std::string& size);

// The renderer plugin `name` for a task at a size (a PluginError saying how to get the mujoco
// renderer when the build has none).
std::shared_ptr<Renderer> make_renderer(const Registry& registry, const std::string& name,
                                        bool shadows, const std::string& task, int width,
                                        int height);

// Env steps per drawn frame so that the video plays in simulated time at o.fps.
int steps_per_frame(const EnvInfo& info, int fps);

// Draws the tiles (`columns` per row) with the renderer plugin and writes o.out; returns a line
// saying what was written ("video: FILE (H.264, 960x240, 250 frames, ...)").
std::string write_video(const Registry& registry, const std::vector<Tile>& tiles, int columns,
                        const VideoOptions& o);

}  // namespace bcpo::cli
