#pragma once
// The `mixture` env backend: engine randomization. It holds one Env per listed backend (made
// through the registry, so it knows no engine), all simulating the same task with the same
// spaces, and adds a categorical context feature `engine` whose value picks the backend of the
// episode. The sampler draws the engine like any other feature, from the run's Rng, with the
// configured weights; the oracle sees it; an encoder has to infer it.
#include <memory>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/env.hpp"
#include "bcpo/plugin.hpp"

namespace bcpo::plugins {

class MixtureEnv final : public Env {
 public:
  // `parts` simulate the same task with identical spaces and context features (checked by
  // make_mixture_env); `names` are their backend names, `weights` the engine draw weights
  // (empty: equally likely).
  MixtureEnv(std::vector<std::string> names, std::vector<std::shared_ptr<Env>> parts,
             std::vector<double> weights);

  const EnvInfo& info() const override { return info_; }
  const Context& context() const override { return in_episode_ ? current_ : pending_; }
  void seed(std::uint64_t seed) override;
  void reset(Eigen::VectorXf& observation) override;
  void step(std::span<const float> action, StepResult& result) override;
  double total_mass() const override;
  // The part of the current (or last) episode's.
  std::span<const double> generalized_coordinates() const override {
    return parts_[active_]->generalized_coordinates();
  }

  // The backend simulating the current episode (the pending one between episodes).
  const std::string& engine() const;
  const Env& part(std::size_t i) const { return *parts_.at(i); }

 protected:
  void apply_context(const Context& context) override;

 private:
  std::size_t engine_of(const Context& context) const;

  EnvInfo info_;
  std::vector<std::string> names_;
  std::vector<std::shared_ptr<Env>> parts_;
  Context pending_, current_;
  std::size_t active_ = 0;  // the part of the current (or last) episode
  bool in_episode_ = false;
};

ConfigSchema mixture_schema();
// Builds the parts from a validated section: `backends` (and `weights`), every key the mixture
// does not own handed to each backend, `options.<backend>` to that one only. A ConfigError names
// the key when a backend is listed twice, is the mixture itself, lacks the task, or differs from
// the first in its spaces, context features, time step or time limit.
std::unique_ptr<Env> make_mixture_env(const ConfigSection& cfg, const EnvArgs& args);

}  // namespace bcpo::plugins
