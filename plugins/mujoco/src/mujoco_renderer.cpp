// The `mujoco` renderer: OSMesa context, the drawn model, the task's camera, the overlay.
#include "mujoco_renderer.hpp"

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"

namespace bcpo::mujoco {

namespace {

// OSMesa is loaded when the first renderer is made, not when the plugin is: a machine without it
// still simulates, trains and evaluates on MuJoCo, and only rendering says what to install.
// RTLD_GLOBAL, so that MuJoCo's OpenGL loader finds OSMesaGetProcAddress among the loaded
// libraries. BCPO_OSMESA_LIBRARY names another library file.
struct OsMesa {
  decltype(&OSMesaCreateContextExt) create_context = nullptr;
  decltype(&OSMesaMakeCurrent) make_current = nullptr;
  decltype(&OSMesaGetCurrentContext) current_context = nullptr;
  decltype(&OSMesaDestroyContext) destroy_context = nullptr;
};

template <typename Function>
void resolve(void* library, const char* name, Function& out) {
  out = reinterpret_cast<Function>(dlsym(library, name));
  if (out == nullptr)
    throw Error(std::string("render/mujoco: the OSMesa library has no ") + name);
}

const OsMesa& osmesa() {
  static const OsMesa api = [] {
    const char* chosen = std::getenv("BCPO_OSMESA_LIBRARY");
    const std::string file = chosen != nullptr && *chosen != '\0' ? chosen : "libOSMesa.so.8";
    void* library = dlopen(file.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (library == nullptr) {
      const char* why = dlerror();
      throw Error(
          "render/mujoco: cannot load OSMesa, the software OpenGL the renderer draws with (" +
          std::string(why != nullptr ? why : file) +
          "): install Debian's libosmesa6 (scripts/install-deps.sh installs it)");
    }
    OsMesa out;
    resolve(library, "OSMesaCreateContextExt", out.create_context);
    resolve(library, "OSMesaMakeCurrent", out.make_current);
    resolve(library, "OSMesaGetCurrentContext", out.current_context);
    resolve(library, "OSMesaDestroyContext", out.destroy_context);
    return out;  // the library stays loaded for the process
  }();
  return api;
}

}  // namespace

// One OSMesa context per renderer: MuJoCo's GL objects (textures, fonts, the offscreen
// framebuffer) live in it, and making it current is all a draw needs to switch renderers.
class OffscreenGl {
 public:
  OffscreenGl(int width, int height)
      : api_(osmesa()),
        width_(width),
        height_(height),
        buffer_(static_cast<std::size_t>(width) * height * 4) {
    context_ = api_.create_context(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!context_)
      throw Error("render/mujoco: OSMesaCreateContextExt failed");
    make_current();
  }
  ~OffscreenGl() {
    // Unbound first: OSMesa frees a context's framebuffer only once no thread has it current.
    if (api_.current_context() == context_)
      api_.make_current(nullptr, nullptr, 0, 0, 0);
    api_.destroy_context(context_);
  }
  OffscreenGl(const OffscreenGl&) = delete;
  OffscreenGl& operator=(const OffscreenGl&) = delete;

  void make_current() {
    if (api_.current_context() == context_)
      return;
    if (!api_.make_current(context_, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_))
      throw Error("render/mujoco: OSMesaMakeCurrent failed");
  }

 private:
  const OsMesa& api_;
  int width_, height_;
  std::vector<unsigned char> buffer_;
  OSMesaContext context_ = nullptr;
};

namespace {

struct CameraView {
  double distance;
  double elevation;  // degrees, negative looks down
  double azimuth;    // degrees; 90 looks along +y at the x-z plane the planar tasks move in
  double height;     // of the point looked at, held fixed so the floor does not bob
};

CameraView camera_view(envs::Task task) {
  switch (task) {
    case envs::Task::cartpole:
      return {5.5, -5.0, 90.0, 0.4};
    case envs::Task::hopper:
    case envs::Task::walker2d:
      return {3.6, -10.0, 90.0, 1.0};
    case envs::Task::halfcheetah:
      return {5.0, -15.0, 90.0, 0.5};
    case envs::Task::ant:
      return {6.0, -30.0, 120.0, 0.5};
    case envs::Task::humanoid:
      return {5.0, -15.0, 90.0, 1.0};
  }
  return {5.0, -15.0, 90.0, 0.5};
}

void insert_after(std::string& text, const std::string& marker, const std::string& what,
                  std::string_view task) {
  const auto at = text.find(marker);
  if (at == std::string::npos)
    throw Error("render/mujoco: the " + std::string(task) + " model has no " + marker);
  const auto end = text.find('>', at);
  text.insert(end + 1, what);
}

}  // namespace

std::string render_xml(std::string_view task) {
  std::string xml(envs::task_mjcf(task));
  insert_after(xml, "<mujoco", R"(
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
    <quality shadowsize="1024"/>
    <map znear="0.01"/>
  </visual>
  <asset>
    <texture name="bcpo_sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.1 0.15 0.2"
             width="64" height="64"/>
    <texture name="bcpo_checker" type="2d" builtin="checker" rgb1="0.82 0.84 0.8"
             rgb2="0.62 0.66 0.62" width="64" height="64"/>
    <material name="bcpo_floor" texture="bcpo_checker" texrepeat="1 1" texuniform="true"/>
  </asset>)",
               task);
  insert_after(xml, "<worldbody", R"(
    <light name="bcpo_sun" directional="true" pos="0 0 5" dir="-0.3 0.3 -1" castshadow="true"
           diffuse="0.6 0.6 0.6"/>)",
               task);
  const auto floor = xml.find("name=\"floor\"");
  if (floor != std::string::npos)
    xml.insert(floor + std::strlen("name=\"floor\""), " material=\"bcpo_floor\"");
  return xml;
}

MujocoRenderer::MujocoRenderer(const std::string& task, int width, int height, bool shadows)
    : spec_(envs::task_spec(task)), width_(width), height_(height) {
  if (width < 16 || height < 16 || width > 4096 || height > 4096) {
    throw Error("render/mujoco: picture size " + std::to_string(width) + "x" +
                std::to_string(height) + " for " + task + " is outside 16..4096 pixels a side");
  }
  gl_ = std::make_unique<OffscreenGl>(width, height);
  ModelPtr model = load_model_from_text(spec_.name + "_render.xml", render_xml(spec_.name));
  model->vis.global.offwidth = width;
  model->vis.global.offheight = height;
  // The texture's own colours on the floor, not the simulation model's flat rgba.
  const int floor = mj_name2id(model.get(), mjOBJ_GEOM, "floor");
  if (floor >= 0)
    std::fill(model->geom_rgba + 4 * floor, model->geom_rgba + 4 * floor + 4, 1.0f);
  world_ = std::make_unique<MujocoWorld>(spec_, envs::task_model(spec_.name), std::move(model));
  const mjModel* m = world_->mj_model();
  zero_qvel_.assign(static_cast<std::size_t>(m->nv), 0.0);
  pixels_.resize(static_cast<std::size_t>(width) * height * 3);
  if (spec_.task != envs::Task::cartpole)
    tracked_body_ = mj_name2id(m, mjOBJ_BODY, "torso");

  mjv_defaultScene(&scene_);
  mjv_defaultCamera(&camera_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&gl_context_);
  mjv_makeScene(m, &scene_, 2000);
  scene_.flags[mjRND_SHADOW] = shadows ? 1 : 0;
  // Text about a twentieth of the picture's height per line: 7 lines leave the body visible.
  const mjtFontScale font = height < 220   ? mjFONTSCALE_50
                            : height < 420 ? mjFONTSCALE_100
                                           : mjFONTSCALE_150;
  mjr_makeContext(m, &gl_context_, font);
  mjr_setBuffer(mjFB_OFFSCREEN, &gl_context_);
  if (gl_context_.currentBuffer != mjFB_OFFSCREEN)
    throw Error("render/mujoco: the OpenGL context has no offscreen framebuffer");
}

MujocoRenderer::~MujocoRenderer() {
  gl_->make_current();
  mjr_freeContext(&gl_context_);
  mjv_freeScene(&scene_);
}

void MujocoRenderer::place_camera() {
  const CameraView view = camera_view(spec_.task);
  camera_.type = mjCAMERA_FREE;
  camera_.distance = view.distance;
  camera_.elevation = view.elevation;
  camera_.azimuth = view.azimuth;
  camera_.lookat[0] = 0.0;
  camera_.lookat[1] = 0.0;
  camera_.lookat[2] = view.height;
  if (tracked_body_ >= 0) {
    // The torso's subtree (for every task, the whole body) followed along the floor.
    const mjData* d = world_->mj_data();
    camera_.lookat[0] = d->subtree_com[3 * tracked_body_];
    camera_.lookat[1] = d->subtree_com[3 * tracked_body_ + 1];
  }
}

void MujocoRenderer::draw(const Context& context, std::span<const double> qpos,
                          std::span<const OverlayLine> overlay, Image& out) {
  const mjModel* m = world_->mj_model();
  if (qpos.size() != static_cast<std::size_t>(m->nq)) {
    throw Error("render/mujoco: " + spec_.name + " has " + std::to_string(m->nq) +
                " generalized coordinates, the state drawn has " + std::to_string(qpos.size()));
  }
  const std::size_t features = spec_.context_features.size();
  if (context.values.size() < features) {
    throw Error("render/mujoco: " + spec_.name + " has " + std::to_string(features) +
                " context features, the context drawn has " +
                std::to_string(context.values.size()));
  }
  gl_->make_current();
  const auto first = context.values.begin();
  if (!std::equal(first, first + static_cast<std::ptrdiff_t>(features), context_values_.begin(),
                  context_values_.end())) {
    context_values_.assign(first, first + static_cast<std::ptrdiff_t>(features));
    world_->set_context(Context{context_values_});
  }
  world_->set_state(qpos, zero_qvel_);
  place_camera();
  mjv_updateScene(m, world_->mj_data(), &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  const mjrRect viewport{0, 0, width_, height_};
  mjr_setBuffer(mjFB_OFFSCREEN, &gl_context_);
  mjr_render(viewport, &scene_, &gl_context_);
  if (!overlay.empty()) {
    // A table of labels and values; lines without labels as one column of text.
    const bool labelled = std::any_of(overlay.begin(), overlay.end(),
                                      [](const OverlayLine& l) { return !l.label.empty(); });
    std::string labels, values_text;
    for (const auto& line : overlay) {
      labels += (labels.empty() ? "" : "\n") + line.label;
      values_text += (values_text.empty() ? "" : "\n") + line.value;
    }
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport,
                labelled ? labels.c_str() : values_text.c_str(),
                labelled ? values_text.c_str() : nullptr, &gl_context_);
  }
  mjr_readPixels(pixels_.data(), nullptr, viewport, &gl_context_);
  out.resize(width_, height_);
  const std::size_t row = static_cast<std::size_t>(width_) * 3;
  for (int y = 0; y < height_; ++y) {
    std::memcpy(out.rgb.data() + static_cast<std::size_t>(y) * row,
                pixels_.data() + static_cast<std::size_t>(height_ - 1 - y) * row, row);
  }
}

ConfigSchema renderer_schema() {
  ConfigSchema schema;
  schema.boolean("shadows", true, "draw shadows (about a third of the drawing time)");
  return schema;
}

std::unique_ptr<Renderer> make_renderer(const ConfigSection& cfg, const RendererArgs& args) {
  return std::make_unique<MujocoRenderer>(args.task, args.width, args.height,
                                          cfg.boolean("shadows"));
}

}  // namespace bcpo::mujoco
