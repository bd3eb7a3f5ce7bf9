#pragma once
// Internal to the MuJoCo backend: the `mujoco` renderer plugin. MuJoCo 2.2's own renderer (mjr_*)
// draws into an OSMesa context (software OpenGL, no display needed) the state of a task given in
// MuJoCo's generalized coordinates of the engine-neutral model, so a Bullet or Box2D episode is
// drawn as the same picture MuJoCo's would be. The drawn model is the task's own MJCF with visual
// additions only (a light, a sky, a checker floor): the same bodies, geoms and qpos, and the
// context's geometry applied by the MujocoWorld the simulation uses.
#include <memory>
#include <span>
#include <vector>

#include <mujoco/mujoco.h>

#include "bcpo/config.hpp"
#include "bcpo/renderer.hpp"
#include "mujoco_world.hpp"

namespace bcpo::mujoco {

// The task's MJCF with the renderer's visual additions (for the tests: same bodies and geoms).
std::string render_xml(std::string_view task);

class OffscreenGl;  // an OSMesa context and its framebuffer

// Draws the overlay as a table of labels and values in the top-left corner; when no line has a
// label, the values as one column of text (how bcpo render labels its tiles).
class MujocoRenderer final : public Renderer {
 public:
  // Throws bcpo::Error naming the task and the size for a size outside [16, 4096] pixels, and
  // when no OpenGL context can be made.
  MujocoRenderer(const std::string& task, int width, int height, bool shadows);
  ~MujocoRenderer() override;

  void draw(const Context& context, std::span<const double> qpos,
            std::span<const OverlayLine> overlay, Image& out) override;

 private:
  void place_camera();

  const envs::TaskSpec& spec_;
  int width_, height_;
  std::unique_ptr<OffscreenGl> gl_;
  std::unique_ptr<MujocoWorld> world_;
  std::vector<double> zero_qvel_;
  std::vector<double> context_values_;  // the context the world has (empty: none yet)
  std::vector<unsigned char> pixels_;   // bottom row first, as OpenGL reads them
  int tracked_body_ = -1;               // -1: a fixed camera (CartPole)
  mjvScene scene_{};
  mjvCamera camera_{};
  mjvOption option_{};
  mjrContext gl_context_{};
};

ConfigSchema renderer_schema();
std::unique_ptr<Renderer> make_renderer(const ConfigSection& cfg, const RendererArgs& args);

}  // namespace bcpo::mujoco
