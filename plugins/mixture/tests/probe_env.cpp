// Three tiny test-only env backends, `probe_a`, `probe_b`, `probe_c`: a point x driven by gain *
// action, reward -|x|, with a configurable observation size, so the mixture's tests can build
// mixtures whose parts agree or differ without a physics engine. Not installed.
#include <cmath>
#include <memory>

#include "bcpo/error.hpp"
#include "bcpo/plugin.hpp"
#include "bcpo/rng.hpp"

namespace {

class ProbeEnv final : public bcpo::Env {
 public:
  ProbeEnv(const std::string& backend, const bcpo::ConfigSection& cfg) {
    info_.backend = backend;
    info_.task = cfg.string("task");
    const auto dim = static_cast<std::size_t>(cfg.integer("obs_dim"));
    info_.observation_space = bcpo::BoxSpace::unbounded(dim);
    info_.action_space = bcpo::BoxSpace::uniform_bounds(1, -1.0f, 1.0f);
    info_.context_space = bcpo::ContextSpace({{.name = "gain",
                                               .unit = "",
                                               .description = "action gain",
                                               .default_value = 1.0,
                                               .valid = {0.1, 10.0},
                                               .train = {0.5, 2.0},
                                               .ood = {0.25, 4.0},
                                               .extreme = {0.1, 10.0}}});
    info_.dt = 0.05;
    info_.max_steps = cfg.count("max_steps");
    // Each backend moves the point a little differently, so tests can tell them apart.
    offset_ = backend == "probe_a" ? 0.0 : backend == "probe_b" ? 0.5 : -0.5;
    pending_ = current_ = info_.context_space.defaults();
  }
  const bcpo::EnvInfo& info() const override { return info_; }
  const bcpo::Context& context() const override { return running_ ? current_ : pending_; }
  void seed(std::uint64_t seed) override { rng_ = bcpo::Rng(seed); }
  void reset(Eigen::VectorXf& observation) override {
    current_ = pending_;
    x_ = rng_.uniform(-1.0, 1.0);
    steps_ = 0;
    running_ = true;
    observe(observation);
  }
  void step(std::span<const float> action, bcpo::StepResult& result) override {
    if (!running_)
      throw bcpo::Error(info_.backend + ": step() outside an episode");
    if (action.size() != 1 || std::isnan(action[0]))
      throw bcpo::Error(info_.backend + ": bad action");
    x_ += (current_.values[0] * action[0] + offset_) * info_.dt;
    ++steps_;
    observe(result.observation);
    result.reward = -std::abs(x_);
    result.terminated = false;
    result.truncated = steps_ >= info_.max_steps;
    if (result.truncated)
      running_ = false;
  }
  double total_mass() const override { return offset_; }

 protected:
  void apply_context(const bcpo::Context& context) override { pending_ = context; }

 private:
  void observe(Eigen::VectorXf& observation) const {
    observation.setConstant(static_cast<Eigen::Index>(info_.observation_space.dim()),
                            static_cast<float>(x_));
  }
  bcpo::EnvInfo info_;
  bcpo::Context pending_, current_;
  bcpo::Rng rng_{0};
  double x_ = 0.0, offset_ = 0.0;
  int steps_ = 0;
  bool running_ = false;
};

bcpo::ConfigSchema probe_schema() {
  bcpo::ConfigSchema schema;
  schema.string("task", "point", "task name (any)");
  schema.integer("obs_dim", 3, "observation size").at_least(1);
  schema.integer("max_steps", 20, "episode length").at_least(1);
  return schema;
}

bcpo::PluginManifest probe_manifest() {
  bcpo::PluginManifest m;
  for (const char* name : {"probe_a", "probe_b", "probe_c"}) {
    m.entries.push_back(
        bcpo::env_backend_plugin(name, "1.0.0", "test-only point env", probe_schema(),
                                 [backend = std::string(name)](const bcpo::ConfigSection& cfg) {
                                   return std::make_unique<ProbeEnv>(backend, cfg);
                                 }));
  }
  return m;
}

}  // namespace

BCPO_PLUGIN(probe_manifest)
