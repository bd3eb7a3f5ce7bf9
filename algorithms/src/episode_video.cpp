// Tiles of recorded episodes drawn frame by frame (episode_video.hpp).
#include "bcpo/episode_video.hpp"

#include <algorithm>

#include <fmt/core.h>

#include "bcpo/error.hpp"

namespace bcpo {

TileRecorder::TileRecorder(Tile& tile, const Env& env, int stride, int max_steps)
    : tile_(tile), env_(env), stride_(std::max(stride, 1)), max_steps_(max_steps) {
  tile_.task = env.info().task;
}

void TileRecorder::record(int step, double episode_return) {
  const auto qpos = env_.generalized_coordinates();
  if (qpos.empty()) {
    throw Error("render: the " + env_.info().backend +
                " backend has no generalized coordinates to draw; render with --backend mujoco, "
                "bullet or box2d");
  }
  tile_.states.push_back(
      TileState{{qpos.begin(), qpos.end()}, env_.context(), episode_, step, episode_return});
}

EpisodeObserver TileRecorder::observer(int episode) {
  episode_ = episode;
  stopped_ = false;
  return [this](int step, double episode_return, const StepResult* last) {
    const bool done = last != nullptr && last->done();
    const bool stop = max_steps_ > 0 && step >= max_steps_;
    if (step % stride_ == 0 || done || stop)
      record(step, episode_return);
    last_step_ = step;
    last_terminated_ = last != nullptr && last->terminated;
    last_truncated_ = last != nullptr && last->truncated && !last->terminated;
    stopped_ = stop && !done;
    return !stop;
  };
}

void TileRecorder::end_episode(double episode_return) {
  tile_.returns.push_back(episode_return);
  tile_.episodes = episode_ + 1;
  if (last_terminated_)
    tile_.ending = fmt::format("terminated at step {}", last_step_);
  else if (last_truncated_)
    tile_.ending = fmt::format("time limit ({} steps)", last_step_);
  else if (stopped_)
    tile_.ending = fmt::format("stopped at step {}", last_step_);
  else
    tile_.ending = fmt::format("ended at step {}", last_step_);
}

namespace {

// The tile's own lines, then one of the episode, step and return, and how it ended. Tiles label
// with values only (no label column): a small tile keeps its body in sight.
std::vector<OverlayLine> overlay_of(const Tile& tile, const TileState& state, bool held) {
  std::vector<OverlayLine> lines = tile.labels;
  std::string progress = tile.episodes > 1
                             ? fmt::format("episode {}/{}  ", state.episode + 1, tile.episodes)
                             : std::string();
  progress += fmt::format("step {}  return {:.1f}", state.step, state.episode_return);
  lines.push_back({"", progress});
  if (held)
    lines.push_back({"", fmt::format("ENDED at step {}", state.step)});
  return lines;
}

void darken(Image& image) {
  for (auto& v : image.rgb)
    v = static_cast<std::uint8_t>(v * 11 / 20);
}

}  // namespace

VideoStats write_tiled_video(const std::vector<Tile>& tiles, const VideoLayout& layout,
                             const std::function<Renderer&(const std::string& task)>& renderer_for,
                             VideoWriter& out) {
  if (tiles.empty())
    throw Error("render: no tile to draw");
  std::size_t frames = 0;
  for (const Tile& t : tiles) {
    if (t.states.empty())
      throw Error("render: a tile recorded no state");
    frames = std::max(frames, t.states.size());
  }
  const int columns = std::clamp(layout.columns, 1, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  VideoStats stats;
  stats.width = columns * layout.tile_width + (columns - 1) * layout.gap;
  stats.height = rows * layout.tile_height + (rows - 1) * layout.gap;
  Image frame, tile_image;
  frame.resize(stats.width, stats.height);
  std::vector<Image> held(tiles.size());  // the darkened last frame of a tile that ended
  for (std::size_t f = 0; f < frames; ++f) {
    std::fill(frame.rgb.begin(), frame.rgb.end(), std::uint8_t{24});
    for (std::size_t i = 0; i < tiles.size(); ++i) {
      const Tile& tile = tiles[i];
      const Image* drawn = &tile_image;
      if (f < tile.states.size()) {
        const TileState& s = tile.states[f];
        renderer_for(tile.task).draw(s.context, s.qpos, overlay_of(tile, s, false), tile_image);
      } else {
        if (held[i].rgb.empty()) {
          const TileState& s = tile.states.back();
          renderer_for(tile.task).draw(s.context, s.qpos, overlay_of(tile, s, true), held[i]);
          darken(held[i]);
        }
        drawn = &held[i];
      }
      if (drawn->width != layout.tile_width || drawn->height != layout.tile_height) {
        throw Error(fmt::format("render: the renderer drew {}x{} for a tile of {}x{}", drawn->width,
                                drawn->height, layout.tile_width, layout.tile_height));
      }
      const int x0 = static_cast<int>(i % static_cast<std::size_t>(columns)) *
                     (layout.tile_width + layout.gap);
      const int y0 = static_cast<int>(i / static_cast<std::size_t>(columns)) *
                     (layout.tile_height + layout.gap);
      for (int y = 0; y < layout.tile_height; ++y)
        std::copy_n(drawn->pixel(0, y), layout.tile_width * 3, frame.pixel(x0, y0 + y));
    }
    out.add(frame);
    ++stats.frames;
  }
  out.finish();
  return stats;
}

}  // namespace bcpo
