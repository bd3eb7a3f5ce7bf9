#pragma once
// The renderer interface: draws a task's state as a picture. A renderer plugin draws one task
// from its generalized coordinates (MuJoCo's qpos of the task's engine-neutral model, what
// Env::generalized_coordinates gives on every engine), so one renderer draws the state of any
// engine the same way: `bcpo render` and the Python package's Env.render() use it.
//
// Contract:
//  - A renderer is made for one task at one picture size (RenderArgs) and is used from one
//    thread at a time (a host that renders in parallel makes one renderer per thread).
//  - draw() validates the coordinates' count against the task (throwing bcpo::Error with the
//    task and both counts), applies the context's geometry (a longer pole is drawn longer),
//    places the task's camera and writes a width x height RGB picture with the overlay lines in
//    its top-left corner.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "bcpo/context.hpp"
#include "bcpo/export.hpp"

namespace bcpo {

// An RGB picture, 3 bytes per pixel, rows from the top.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;

  void resize(int w, int h) {
    width = w;
    height = h;
    rgb.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3, 0);
  }
  std::uint8_t* pixel(int x, int y) {
    return rgb.data() + (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                         static_cast<std::size_t>(x)) *
                            3;
  }
  const std::uint8_t* pixel(int x, int y) const {
    return rgb.data() + (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                         static_cast<std::size_t>(x)) *
                            3;
  }
};

// One line of the text overlay: a label and its value ("kappa", "0.50").
struct OverlayLine {
  std::string label;
  std::string value;
};

// What the host hands a renderer's factory besides its config section.
struct RendererArgs {
  std::string task;  // "hopper"
  int width = 480;   // pixels
  int height = 360;
};

class BCPO_API Renderer {
 public:
  virtual ~Renderer() = default;
  // Draws the task in the state `qpos` under `context` (its feature values in the task's
  // order; a composite backend's extra features after them are ignored).
  virtual void draw(const Context& context, std::span<const double> qpos,
                    std::span<const OverlayLine> overlay, Image& out) = 0;
};

}  // namespace bcpo
