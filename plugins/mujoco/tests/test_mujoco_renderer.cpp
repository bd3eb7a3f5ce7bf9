// Tests of the `mujoco` renderer: it draws the task (not a blank or constant picture), the
// context's geometry (a longer pole covers more pixels), the state (a fallen Hopper is another
// picture), the same picture of the same state whichever engine reached it, the overlay, and
// refuses wrong input with the task and the counts; and the plugin offers it through the registry.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "message_of.hpp"

#include "bcpo/config.hpp"
#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "mujoco_renderer.hpp"

namespace {

using bcpo::test::message_of;
using Catch::Matchers::Contains;

bcpo::Context default_context(const std::string& task) {
  bcpo::Context c;
  for (const auto& f : bcpo::envs::task_spec(task).context_features)
    c.values.push_back(f.default_value);
  return c;
}

std::vector<double> qpos0(const std::string& task) {
  return bcpo::envs::task_model(task).qpos0;
}

// Pixels within `tolerance` (per channel, 0-255) of a colour.
int count_near(const bcpo::Image& image, int r, int g, int b, int tolerance) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < image.rgb.size(); i += 3) {
    n += std::abs(image.rgb[i] - r) <= tolerance && std::abs(image.rgb[i + 1] - g) <= tolerance &&
         std::abs(image.rgb[i + 2] - b) <= tolerance;
  }
  return n;
}

// Share of pixels that differ between two pictures of one size.
double changed_share(const bcpo::Image& a, const bcpo::Image& b) {
  REQUIRE(a.rgb.size() == b.rgb.size());
  int changed = 0;
  for (std::size_t i = 0; i + 2 < a.rgb.size(); i += 3) {
    changed += a.rgb[i] != b.rgb[i] || a.rgb[i + 1] != b.rgb[i + 1] || a.rgb[i + 2] != b.rgb[i + 2];
  }
  return static_cast<double>(changed) / static_cast<double>(a.rgb.size() / 3);
}

// Pixels of the pole's colour (rgba 0.8 0.5 0.2 in cartpole.xml, shaded by the lights).
int orange_pixels(const bcpo::Image& image) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < image.rgb.size(); i += 3) {
    const int r = image.rgb[i], g = image.rgb[i + 1], b = image.rgb[i + 2];
    n += r > 80 && r > g + 30 && g > b + 20;
  }
  return n;
}

}  // namespace

TEST_CASE("the renderer draws the task: the picture has the given size and is not constant") {
  bcpo::mujoco::MujocoRenderer renderer("hopper", 160, 120, true);
  bcpo::Image image;
  renderer.draw(default_context("hopper"), qpos0("hopper"), {}, image);
  REQUIRE(image.width == 160);
  REQUIRE(image.height == 120);
  REQUIRE(image.rgb.size() == 160u * 120u * 3u);
  const auto [lo, hi] = std::minmax_element(image.rgb.begin(), image.rgb.end());
  CHECK(*hi - *lo > 100);
  // Sky above, checker floor below: the rows differ between the top and the bottom.
  const auto* top = image.pixel(5, 5);
  const auto* bottom = image.pixel(5, 115);
  CHECK(std::abs(top[0] - bottom[0]) + std::abs(top[1] - bottom[1]) + std::abs(top[2] - bottom[2]) >
        30);
  // The body's colour (0.8 0.6 0.4) is in the picture.
  CHECK(count_near(image, 204, 153, 102, 60) > 100);
}

TEST_CASE("the renderer draws the same state as the same picture, and another state differently") {
  bcpo::mujoco::MujocoRenderer renderer("hopper", 120, 90, true);
  const auto context = default_context("hopper");
  auto state = qpos0("hopper");
  bcpo::Image first, again, moved;
  renderer.draw(context, state, {}, first);
  renderer.draw(context, state, {}, again);
  CHECK(first.rgb == again.rgb);
  state[2] = 1.2;  // the torso pitched forward
  renderer.draw(context, state, {}, moved);
  CHECK(changed_share(first, moved) > 0.01);
}

TEST_CASE("the renderer draws the context's geometry: a longer pole covers more of the picture") {
  bcpo::mujoco::MujocoRenderer renderer("cartpole", 200, 150, false);
  const auto& spec = bcpo::envs::task_spec("cartpole");
  auto context = default_context("cartpole");
  bcpo::Image short_pole, long_pole;
  context.values[bcpo::envs::kPoleLength] =
      spec.context_features[bcpo::envs::kPoleLength].default_value;
  renderer.draw(context, qpos0("cartpole"), {}, short_pole);
  context.values[bcpo::envs::kPoleLength] *= 2.0;
  renderer.draw(context, qpos0("cartpole"), {}, long_pole);
  const int short_count = orange_pixels(short_pole);
  const int long_count = orange_pixels(long_pole);
  INFO("pole pixels: " << short_count << " at the default length, " << long_count << " at twice");
  CHECK(short_count > 20);
  CHECK(long_count > 1.5 * short_count);
}

TEST_CASE("Hopper at kappa 0.5 and 2.5 under the same actions is drawn differently") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  bcpo::mujoco::MujocoRenderer renderer("hopper", 120, 90, false);
  std::vector<bcpo::Image> frames;
  for (const double kappa : {0.5, 2.5}) {
    bcpo::ConfigNode node = bcpo::parse_yaml("backend: mujoco\ntask: hopper\n", "t.yaml");
    const auto env = registry.make_env(node);
    auto context = default_context("hopper");
    context.values[bcpo::envs::kKappa] = kappa;
    env->set_context(context);
    env->seed(1);
    Eigen::VectorXf obs;
    env->reset(obs);
    bcpo::StepResult step;
    const std::vector<float> push(env->info().action_space.dim(), 0.5f);
    for (int t = 0; t < 25 && !step.done(); ++t)
      env->step(push, step);
    frames.emplace_back();
    renderer.draw(env->context(), env->generalized_coordinates(), {}, frames.back());
  }
  CHECK(changed_share(frames[0], frames[1]) > 0.005);
}

TEST_CASE("the overlay writes text in the top-left corner") {
  bcpo::mujoco::MujocoRenderer renderer("walker2d", 200, 150, false);
  const auto context = default_context("walker2d");
  bcpo::Image plain, labelled;
  renderer.draw(context, qpos0("walker2d"), {}, plain);
  const std::vector<bcpo::OverlayLine> overlay{{"task", "walker2d"}, {"kappa", "1.00"}};
  renderer.draw(context, qpos0("walker2d"), overlay, labelled);
  // Two lines of text: the top rows change, the bottom half (the body, the floor) does not.
  int changed_top = 0, changed_bottom = 0;
  for (int y = 0; y < 150; ++y) {
    for (int x = 0; x < 200; ++x) {
      const bool differs =
          !std::equal(plain.pixel(x, y), plain.pixel(x, y) + 3, labelled.pixel(x, y));
      if (y < 40 && x < 100)
        changed_top += differs;
      if (y >= 75)
        changed_bottom += differs;
    }
  }
  CHECK(changed_top > 100);
  CHECK(changed_bottom == 0);
}

TEST_CASE("a Bullet or Box2D state is drawn as MuJoCo draws the same coordinates") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  bcpo::mujoco::MujocoRenderer renderer("hopper", 120, 90, false);
  for (const std::string backend : {"mujoco", "bullet", "box2d"}) {
    INFO(backend);
    bcpo::ConfigNode node = bcpo::parse_yaml("backend: " + backend + "\ntask: hopper\n", "t.yaml");
    const auto env = registry.make_env(node);
    env->seed(3);
    Eigen::VectorXf obs;
    env->reset(obs);
    const auto start = std::vector<double>(env->generalized_coordinates().begin(),
                                           env->generalized_coordinates().end());
    REQUIRE(start.size() == qpos0("hopper").size());
    bcpo::StepResult step;
    const std::vector<float> zero(env->info().action_space.dim(), 0.0f);
    for (int t = 0; t < 40 && !step.done(); ++t)
      env->step(zero, step);
    const auto later = env->generalized_coordinates();
    // The engine moved the body (it fell for 40 steps), and the picture follows the coordinates.
    CHECK(std::abs(later[1] - start[1]) > 1e-3);
    bcpo::Image from_env, from_copy, at_start;
    renderer.draw(env->context(), later, {}, from_env);
    const std::vector<double> copy(later.begin(), later.end());
    renderer.draw(env->context(), copy, {}, from_copy);
    renderer.draw(env->context(), start, {}, at_start);
    CHECK(from_env.rgb == from_copy.rgb);
    CHECK(changed_share(at_start, from_env) > 0.001);
  }
}

TEST_CASE("the renderer refuses a wrong state, context or size with the task and the counts") {
  bcpo::mujoco::MujocoRenderer renderer("hopper", 64, 48, false);
  bcpo::Image image;
  const std::vector<double> short_state(3, 0.0);
  CHECK_THAT(message_of<bcpo::Error>(
                 [&] { renderer.draw(default_context("hopper"), short_state, {}, image); }),
             Contains("hopper has 6 generalized coordinates") && Contains("has 3"));
  CHECK_THAT(
      message_of<bcpo::Error>([&] { renderer.draw(bcpo::Context{}, qpos0("hopper"), {}, image); }),
      Contains("context features"));
  CHECK_THAT(message_of<bcpo::Error>([] { bcpo::mujoco::MujocoRenderer("hopper", 8, 48, false); }),
             Contains("8x48") && Contains("16..4096"));
  CHECK_THAT(message_of<bcpo::Error>([] { bcpo::mujoco::MujocoRenderer("hoper", 64, 48, false); }),
             Contains("hoper"));
}

TEST_CASE("the mujoco plugin offers the renderer through the registry, with its keys checked") {
  bcpo::Registry registry({bcpo::SearchDir{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto& record = registry.find(bcpo::PluginKind::renderer, "mujoco");
  CHECK(record.entry.kind == bcpo::PluginKind::renderer);
  bcpo::ConfigNode node = bcpo::parse_yaml("name: mujoco\nshadows: false\n", "render.yaml");
  bcpo::RendererArgs args;
  args.task = "ant";
  args.width = 96;
  args.height = 64;
  const auto renderer = registry.make_renderer(node, args);
  bcpo::Image image;
  renderer->draw(default_context("ant"), qpos0("ant"), {}, image);
  CHECK(image.width == 96);
  CHECK(image.height == 64);
  bcpo::ConfigNode typo = bcpo::parse_yaml("name: mujoco\nshadow: false\n", "render.yaml");
  CHECK_THAT(message_of<bcpo::ConfigError>([&] { (void)registry.make_renderer(typo, args); }),
             Contains("render.yaml:2") && Contains("shadow"));
}

TEST_CASE("the drawn model has the simulation model's bodies, geoms and coordinates") {
  for (const auto& embedded : bcpo::envs::embedded_mjcf()) {
    const std::string task(embedded.task);
    INFO(task);
    const auto simulated = bcpo::mujoco::load_task_model(task);
    const auto drawn =
        bcpo::mujoco::load_model_from_text(task + ".xml", bcpo::mujoco::render_xml(task));
    CHECK(drawn->nbody == simulated->nbody);
    CHECK(drawn->ngeom == simulated->ngeom);
    CHECK(drawn->nq == simulated->nq);
    CHECK(drawn->nv == simulated->nv);
    CHECK(drawn->nlight == simulated->nlight + 1);
  }
}
