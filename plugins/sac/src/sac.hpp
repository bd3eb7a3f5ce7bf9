#pragma once
// Soft Actor-Critic (Haarnoja et al. 2018) on the augmented state [s, z]: a tanh-squashed
// Gaussian actor, twin critics with Polyak-averaged targets, and an entropy weight that is fixed
// or tuned toward a target entropy.
#include <cstdint>
#include <vector>

#include "bcpo/agent.hpp"
#include "bcpo/config.hpp"
#include "bcpo/nn/distributions.hpp"
#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/nn/twin_critic.hpp"
#include "bcpo/parallel.hpp"

namespace bcpo::sac {

struct SacOptions {
  double gamma = 0.99;
  double tau = 0.005;
  double alpha = 0.1;  // initial (or fixed) entropy weight
  bool tune_alpha = false;
  double target_entropy = 0.0;  // used when tune_alpha; default -|A|
  double actor_lr = 3e-4, critic_lr = 3e-4, alpha_lr = 3e-4;
  nn::LrSchedule lr_schedule;  // scales the three rates above
  double log_std_min = -5.0, log_std_max = 2.0;
  double max_grad_norm = 0.0;
  nn::MlpSpec actor, critic;  // input/output sizes are filled in by the agent
};

ConfigSchema config_schema();
SacOptions options_from_config(const ConfigSection& section, const AgentArgs& args);

class Sac final : public Agent {
 public:
  Sac(const SacOptions& options, const AgentArgs& args);
  // The optimizers point into the networks and at log_alpha_: not copyable or movable.
  Sac(const Sac&) = delete;
  Sac& operator=(const Sac&) = delete;

  void act(std::span<const float> observation, std::span<const float> latent, bool deterministic,
           Rng& rng, std::span<float> action) override;
  MetricsView update(const TransitionBatch& batch, Rng& rng) override;
  std::int64_t update_count() const override { return updates_; }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  double alpha() const { return std::exp(log_alpha_.value(0, 0)); }
  nn::Mlp<float>& actor() { return actor_; }
  nn::Mlp<float>& critic1() { return critics_.q1(); }
  const nn::Adam<float>& actor_optimizer() const { return actor_opt_; }
  const nn::Adam<float>& critic_optimizer() const { return critics_.optimizer(); }
  nn::Mlp<float>& target_critic1() { return critics_.q1_target(); }

 private:
  using MatrixF = nn::Matrix<float>;
  using VectorF = nn::Vector<float>;
  // Actor head -> mean and log std (softly bounded to [log_std_min, log_std_max]).
  void split_head(const MatrixF& head, MatrixF& mean, MatrixF& log_std) const;
  // The steps of update(), in order; the comments in sac.cpp say what runs beside what.
  void sample_actions();
  void update_critics(const TransitionBatch& batch);
  void update_actor_and_alpha();
  std::vector<nn::ParameterGroup> groups() const;
  nn::AgentSizes sizes() const { return {obs_dim_, latent_dim_, act_dim_}; }

  SacOptions options_;
  int obs_dim_, latent_dim_, act_dim_;
  nn::ActionScaler scaler_;
  WorkerPool pool_;  // before the networks: the critics take it at construction
  nn::Mlp<float> actor_;
  nn::TwinCritic critics_;
  nn::Parameter<float> log_alpha_;
  nn::Adam<float> actor_opt_, alpha_opt_;
  std::int64_t updates_ = 0;

  // Workspaces, sized on the first update.
  MatrixF state_, next_state_, unit_actions_, critic_input_, next_critic_input_, pi_critic_input_;
  const MatrixF* head_ = nullptr;  // the actor's forward output, read again by its backward
  MatrixF mean_, log_std_, eps_, next_eps_, pi_action_, next_head_, next_mean_, next_log_std_,
      next_action_, target_, grad_action_, grad_head_, grad_mean_, grad_log_std_, grad_min_q_,
      log_std_slope_;
  VectorF log_prob_, next_log_prob_, grad_log_prob_;
  nn::TanhGaussian<float> policy_, next_policy_;
  MatrixF act_input_, act_head_, act_mean_, act_log_std_, act_eps_, act_unit_;
  VectorF act_log_prob_;
  nn::TanhGaussian<float> act_policy_;
  std::vector<Metric> metrics_;
  // Actor loss: the batch columns where critic 1 (resp. 2) is the smaller Q.
  std::vector<Eigen::Index> q1_smaller_, q2_smaller_;
  double critic_loss_ = 0, actor_loss_ = 0, entropy_ = 0;
};

}  // namespace bcpo::sac
