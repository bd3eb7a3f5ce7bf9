#pragma once
// Videos of episodes, tiled: bcpo render records each tile's episodes as states (generalized
// coordinates, context, step, return), then draws every tile frame by frame with a renderer
// plugin and writes the tiled frames (video.hpp). A state is a few hundred bytes where a frame is
// a few hundred kilobytes, so a long video of many tiles needs little memory, and tiles of any
// engine are drawn the same way.
//
// Each tile is labelled by the renderer's overlay (its own lines, then the episode, step and
// return so far). A tile whose episodes ended before the longest holds its last frame, darkened,
// marked "ENDED at step 312".
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bcpo/context.hpp"
#include "bcpo/env.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/renderer.hpp"
#include "bcpo/video.hpp"

namespace bcpo {

struct TileState {
  std::vector<double> qpos;
  Context context;
  int episode = 0;  // 0-based
  int step = 0;     // steps taken in the episode
  double episode_return = 0.0;
};

struct Tile {
  std::string task;
  std::vector<OverlayLine> labels;  // drawn first: engine, method, context values ...
  std::vector<TileState> states;    // every drawn state, in order
  std::vector<double> returns;      // per finished (or stopped) episode
  int episodes = 0;
  std::string
      ending;  // of the last episode: "fell at step 312", "time limit", "stopped at step 500"
};

// Records an Env's states into a tile every `stride` steps (the first and last of each episode
// always), and stops an episode after `max_steps` steps (0: no limit). Throws bcpo::Error naming
// the backend when its Env has no generalized coordinates to draw.
class TileRecorder {
 public:
  TileRecorder(Tile& tile, const Env& env, int stride, int max_steps);
  // The observer of episode `episode` (PolicyEpisodes::run's), and its end, once it returned.
  EpisodeObserver observer(int episode);
  void end_episode(double episode_return);

 private:
  void record(int step, double episode_return);

  Tile& tile_;
  const Env& env_;
  int stride_, max_steps_;
  int episode_ = 0;
  int last_step_ = 0;
  bool last_terminated_ = false;
  bool last_truncated_ = false;
  bool stopped_ = false;
};

struct VideoLayout {
  int tile_width = 320;
  int tile_height = 240;
  int columns = 1;
  int gap = 4;  // pixels between tiles
};

struct VideoStats {
  long long frames = 0;
  int width = 0, height = 0;
};

// Draws the tiles side by side (`columns` per row, in order) frame by frame and hands each frame
// to `out`; `renderer_for` gives a renderer of a task at the tile size. Calls out.finish().
VideoStats write_tiled_video(const std::vector<Tile>& tiles, const VideoLayout& layout,
                             const std::function<Renderer&(const std::string& task)>& renderer_for,
                             VideoWriter& out);

}  // namespace bcpo
