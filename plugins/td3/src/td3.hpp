#pragma once
// Twin Delayed DDPG (Fujimoto et al. 2018) on the augmented state [s, z]: a deterministic
// tanh-bounded actor, twin critics trained on the smaller of two target critics at a smoothed
// target action, and an actor (plus every target network) updated every policy_delay updates.
#include <cstdint>
#include <vector>

#include "bcpo/agent.hpp"
#include "bcpo/config.hpp"
#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/nn/twin_critic.hpp"
#include "bcpo/parallel.hpp"

namespace bcpo::td3 {

struct Td3Options {
  double gamma = 0.99;
  double tau = 0.005;
  double actor_lr = 3e-4, critic_lr = 3e-4;
  nn::LrSchedule lr_schedule;      // scales the two rates above
  std::int64_t policy_delay = 2;   // actor and target updates every this many updates
  double policy_noise = 0.2;       // std of the target policy smoothing noise (unit box)
  double noise_clip = 0.5;         // the smoothing noise is clipped to +-noise_clip
  double exploration_noise = 0.1;  // std of the acting noise (unit box)
  double max_grad_norm = 0.0;
  nn::MlpSpec actor, critic;  // input/output sizes are filled in by the agent
};

ConfigSchema config_schema();
Td3Options options_from_config(const ConfigSection& section, const AgentArgs& args);

class Td3 final : public Agent {
 public:
  Td3(const Td3Options& options, const AgentArgs& args);
  // The optimizers point into the networks: not copyable or movable.
  Td3(const Td3&) = delete;
  Td3& operator=(const Td3&) = delete;

  void act(std::span<const float> observation, std::span<const float> latent, bool deterministic,
           Rng& rng, std::span<float> action) override;
  MetricsView update(const TransitionBatch& batch, Rng& rng) override;
  std::int64_t update_count() const override { return updates_; }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  const Td3Options& options() const { return options_; }
  nn::Mlp<float>& actor() { return actor_; }
  nn::Mlp<float>& target_actor() { return actor_target_; }
  nn::Mlp<float>& critic1() { return critics_.q1(); }
  const nn::Adam<float>& actor_optimizer() const { return actor_opt_; }
  const nn::Adam<float>& critic_optimizer() const { return critics_.optimizer(); }
  nn::Mlp<float>& critic2() { return critics_.q2(); }
  nn::Mlp<float>& target_critic1() { return critics_.q1_target(); }
  nn::Mlp<float>& target_critic2() { return critics_.q2_target(); }

 private:
  using MatrixF = nn::Matrix<float>;
  // The steps of update(); the comments in td3.cpp say what runs beside what.
  void target_actions(bool actor_step);
  void update_critics(const TransitionBatch& batch);
  void update_actor_and_targets();
  std::vector<nn::ParameterGroup> groups() const;
  nn::AgentSizes sizes() const { return {obs_dim_, latent_dim_, act_dim_}; }

  Td3Options options_;
  int obs_dim_, latent_dim_, act_dim_;
  nn::ActionScaler scaler_;
  WorkerPool pool_;
  nn::Mlp<float> actor_, actor_target_;
  nn::TwinCritic critics_;
  nn::Adam<float> actor_opt_;
  std::int64_t updates_ = 0;
  // Parameter lists, built once (the hot path allocates nothing).
  nn::ParameterList<float> actor_params_, actor_target_params_;

  // Workspaces, sized on the first update.
  MatrixF state_, next_state_, unit_actions_, critic_input_, next_critic_input_, pi_critic_input_;
  MatrixF next_action_, noise_, target_, grad_q_, grad_action_;
  MatrixF act_input_, act_unit_, act_noise_;
  std::vector<Metric> metrics_;
  double critic_loss_ = 0, actor_loss_ = 0;
};

}  // namespace bcpo::td3
