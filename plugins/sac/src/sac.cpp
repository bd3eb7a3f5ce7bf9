#include "sac.hpp"

#include <cmath>
#include <istream>
#include <ostream>

#include "bcpo/error.hpp"

namespace bcpo::sac {

namespace {
constexpr const char* kName = "sac";
}

ConfigSchema config_schema() {
  ConfigSchema s;
  s.number("gamma", 0.99, "discount factor").greater_than(0).at_most(1);
  s.number("tau", 0.005, "Polyak factor of the target critics").greater_than(0).at_most(1);
  s.number("alpha", 0.1, "entropy weight (the initial one when tune_alpha)").greater_than(0);
  s.boolean("tune_alpha", false, "learn alpha toward target_entropy");
  s.optional("target_entropy", ParamType::number, "entropy target when tuning (default -|A|)");
  s.number("lr", 3e-4, "learning rate of actor, critics and alpha").greater_than(0);
  s.optional("actor_lr", ParamType::number, "actor learning rate (default lr)").greater_than(0);
  s.optional("critic_lr", ParamType::number, "critic learning rate (default lr)").greater_than(0);
  s.optional("alpha_lr", ParamType::number, "alpha learning rate (default lr)").greater_than(0);
  nn::declare_lr_schedule_keys(s);
  s.number("log_std_min", -5.0, "lower bound of the policy's log std");
  s.number("log_std_max", 2.0, "upper bound of the policy's log std");
  s.number("max_grad_norm", 0.0, "clip each network's gradient norm (0: off)").at_least(0);
  nn::declare_mlp_keys(s, "actor_", {256, 256}, nn::Norm::none, nn::Activation::relu, "actor");
  nn::declare_mlp_keys(s, "critic_", {256, 256}, nn::Norm::none, nn::Activation::relu, "critics");
  return s;
}

SacOptions options_from_config(const ConfigSection& c, const AgentArgs& args) {
  SacOptions o;
  o.gamma = c.number("gamma");
  o.tau = c.number("tau");
  o.alpha = c.number("alpha");
  o.tune_alpha = c.boolean("tune_alpha");
  const double lr = c.number("lr");
  o.actor_lr = c.has("actor_lr") ? c.number("actor_lr") : lr;
  o.critic_lr = c.has("critic_lr") ? c.number("critic_lr") : lr;
  o.alpha_lr = c.has("alpha_lr") ? c.number("alpha_lr") : lr;
  o.lr_schedule = nn::lr_schedule_from_config(c, args.planned_updates);
  o.target_entropy = c.has("target_entropy") ? c.number("target_entropy")
                                             : -static_cast<double>(args.action_space.dim());
  o.log_std_min = c.number("log_std_min");
  o.log_std_max = c.number("log_std_max");
  if (!(o.log_std_min < o.log_std_max)) {
    c.fail("log_std_max", "must be above log_std_min (" + std::to_string(o.log_std_min) + ")");
  }
  o.max_grad_norm = c.number("max_grad_norm");
  const auto in = args.observation_dim + args.latent_dim;
  const auto act = static_cast<Eigen::Index>(args.action_space.dim());
  o.actor = nn::MlpSpec::from_config(c, "actor_", in, 2 * act);
  o.critic = nn::MlpSpec::from_config(c, "critic_", in + act, 1);
  return o;
}

namespace {
nn::MlpSpec sized(nn::MlpSpec spec, Eigen::Index in, Eigen::Index out) {
  spec.input_dim = in;
  spec.output_dim = out;
  return spec;
}

Rng init_rng(std::uint64_t seed) {
  return Rng::derive(seed, "sac-init");
}

}  // namespace

// The critics' target y = r + gamma (1 - terminated) (min(Q1', Q2') - alpha log pi(a' | s')),
// with its roundings written out: GCC contracts products into FMAs (-ffp-contract=fast) by the
// code around an expression, so an Eigen expression here gave other bits wherever it moved. The
// FMAs below are those the earlier inline expression compiled to (vectorized four or eight wide,
// min - alpha log pi fused; the last n mod 4 columns unfused), so runs keep their bits.
#if defined(__GNUC__) && !defined(__clang__)
[[gnu::optimize("fp-contract=off")]]
#endif
void soft_target(const TransitionBatch& batch, const nn::Matrix<float>& q1_next,
                 const nn::Matrix<float>& q2_next, const nn::Vector<float>& next_log_prob,
                 float alpha, float gamma, nn::Matrix<float>& target) {
  const Eigen::Index n = batch.size();
  const Eigen::Index fused = n - n % 4;
  target.resize(1, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const float low = std::min(q1_next(0, i), q2_next(0, i));
    const float soft =
        i < fused ? std::fma(-alpha, next_log_prob[i], low) : low - alpha * next_log_prob[i];
    const float discount = (1.0f - batch.terminated[i]) * gamma;
    target(0, i) = std::fma(discount, soft, batch.rewards[i]);
  }
}

Sac::Sac(const SacOptions& o, const AgentArgs& args)
    : options_(o),
      obs_dim_(args.observation_dim),
      latent_dim_(args.latent_dim),
      act_dim_(static_cast<int>(args.action_space.dim())),
      scaler_(args.action_space, kName),
      pool_(args.threads),
      actor_([&] {
        Rng rng = init_rng(args.seed);
        return nn::Mlp<float>(sized(o.actor, obs_dim_ + latent_dim_, 2 * act_dim_), rng, "actor");
      }()),
      critics_(sized(o.critic, obs_dim_ + latent_dim_ + act_dim_, 1), args.seed, "sac-q1", "sac-q2",
               {.lr = o.critic_lr, .max_grad_norm = o.max_grad_norm}, &pool_),
      log_alpha_{"log_alpha", MatrixF::Constant(1, 1, static_cast<float>(std::log(o.alpha))),
                 MatrixF::Zero(1, 1)},
      actor_opt_(actor_.parameters(), {.lr = o.actor_lr, .max_grad_norm = o.max_grad_norm}),
      alpha_opt_({&log_alpha_}, {.lr = o.alpha_lr}) {
  if (obs_dim_ < 1 || latent_dim_ < 0)
    throw Error("sac: bad observation or latent size");
  if (!(o.gamma > 0 && o.gamma <= 1))
    throw Error("sac: gamma must be in (0, 1]");
  if (!(o.tau > 0 && o.tau <= 1))
    throw Error("sac: tau must be in (0, 1]");
  // Every network splits its products over the pool where no bit changes (layers.hpp); the
  // critics were given it.
  actor_.set_pool(&pool_);
  metrics_ = {{"critic_loss", 0}, {"actor_loss", 0}, {"alpha", 0}, {"entropy", 0}, {"q", 0}};
  // A scheduled run logs the factor of its rates (a metrics.csv column).
  if (options_.lr_schedule.linear)
    metrics_.push_back({"lr_scale", 0});
}

void Sac::split_head(const MatrixF& head, MatrixF& mean, MatrixF& log_std) const {
  const auto lo = static_cast<float>(options_.log_std_min);
  const auto hi = static_cast<float>(options_.log_std_max);
  // The head's two halves, in one pass over its columns (Eigen's copies of its strided blocks
  // spent more in index arithmetic than in copying).
  const Eigen::Index n = head.cols();
  mean.resize(act_dim_, n);
  log_std.resize(act_dim_, n);
  for (Eigen::Index b = 0; b < n; ++b) {
    const float* column = head.col(b).data();
    for (int i = 0; i < act_dim_; ++i) {
      mean(i, b) = column[i];
      log_std(i, b) = column[act_dim_ + i];
    }
  }
  // Smoothly bounded: lo + (hi - lo) (tanh(x) + 1) / 2 keeps a gradient everywhere. On the
  // contiguous copy, Eigen's tanh runs on vectors (over the head's strided rows it ran one
  // element at a time; the same bits).
  log_std.array() = lo + 0.5f * (hi - lo) * (log_std.array().tanh() + 1.0f);
}

void Sac::act(std::span<const float> observation, std::span<const float> latent, bool deterministic,
              Rng& rng, std::span<float> action) {
  if (observation.size() != static_cast<std::size_t>(obs_dim_) ||
      latent.size() != static_cast<std::size_t>(latent_dim_) ||
      action.size() != static_cast<std::size_t>(act_dim_)) {
    throw Error("sac: act() got observation/latent/action of sizes " +
                std::to_string(observation.size()) + "/" + std::to_string(latent.size()) + "/" +
                std::to_string(action.size()) + ", expected " + std::to_string(obs_dim_) + "/" +
                std::to_string(latent_dim_) + "/" + std::to_string(act_dim_));
  }
  act_input_.resize(obs_dim_ + latent_dim_, 1);
  for (int i = 0; i < obs_dim_; ++i)
    act_input_(i, 0) = observation[i];
  for (int i = 0; i < latent_dim_; ++i)
    act_input_(obs_dim_ + i, 0) = latent[i];
  actor_.infer(act_input_, act_head_);
  split_head(act_head_, act_mean_, act_log_std_);
  if (deterministic) {
    act_unit_ = act_mean_.array().tanh().matrix();
  } else {
    nn::standard_normal(rng, act_dim_, 1, act_eps_);
    act_policy_.forward(act_mean_, act_log_std_, act_eps_, act_unit_, act_log_prob_);
  }
  scaler_.to_env(act_unit_.col(0), action);
}

// Both policy samples of an update: a' ~ pi(s') for the critics' target and a~ ~ pi(s) for the
// actor's loss. The actor does not change before its own step, so a~ can be drawn before the
// critics move, beside a' (infer() and forward() use separate buffers); the noise is drawn in
// the serial algorithm's order, first a''s and then a~'s.
void Sac::sample_actions() {
  // The forward pass stays on the calling thread, where the actor's backward pass reads its
  // caches. Both threads first read the actor's values (Adam::prefetch_values: half of them
  // were written by the other thread's share of the last step).
  actor_opt_.prefetch_values(&pool_);
  pool_.run(
      [&] {
        head_ = &actor_.forward(state_);
        split_head(*head_, mean_, log_std_);
        policy_.forward(mean_, log_std_, eps_, pi_action_, log_prob_);
        nn::stack_rows(state_, pi_action_, pi_critic_input_);
      },
      [&] {
        actor_.infer(next_state_, next_head_);
        split_head(next_head_, next_mean_, next_log_std_);
        next_policy_.forward(next_mean_, next_log_std_, next_eps_, next_action_, next_log_prob_);
        nn::stack_rows(next_state_, next_action_, next_critic_input_);
      });
}

void Sac::update_critics(const TransitionBatch& batch) {
  const float gamma = static_cast<float>(options_.gamma);
  const float alpha = static_cast<float>(this->alpha());
  critics_.target_values(next_critic_input_);
  soft_target(batch, critics_.q1_next(), critics_.q2_next(), next_log_prob_, alpha, gamma, target_);

  // Both critics regress on it, side by side: loss = mean (Q1 - y)^2 + mean (Q2 - y)^2.
  nn::stack_rows(state_, unit_actions_, critic_input_);
  critic_loss_ = critics_.fit(critic_input_, target_, kName, updates_);
}

void Sac::update_actor_and_alpha() {
  const Eigen::Index n = state_.cols();
  const float alpha = static_cast<float>(this->alpha());
  // Actor: minimise mean(alpha log pi(a~ | s) - min Q(s, a~)), a~ reparameterised (sampled in
  // sample_actions), through the critics just updated.
  const MatrixF* q1 = nullptr;
  const MatrixF* q2 = nullptr;
  pool_.run([&] { q1 = &critics_.q1().forward(pi_critic_input_); },
            [&] { q2 = &critics_.q2().forward(pi_critic_input_); });
  // dL/dQ = -1/n through the smaller critic of each sample, so each critic backpropagates only
  // the columns where it is the smaller one (half the work of two full backward passes);
  // input gradients only.
  q1_smaller_.clear();
  q2_smaller_.clear();
  double q_min_sum = 0;
  for (Eigen::Index b = 0; b < n; ++b) {
    const bool first = (*q1)(0, b) <= (*q2)(0, b);
    (first ? q1_smaller_ : q2_smaller_).push_back(b);
    q_min_sum += first ? (*q1)(0, b) : (*q2)(0, b);
  }
  actor_loss_ = (alpha * log_prob_.sum() - q_min_sum) / static_cast<double>(n);
  nn::check_finite(actor_loss_, "actor loss", kName, updates_);
  grad_action_.resize(act_dim_, n);
  grad_min_q_.setConstant(1, n, -1.0f / static_cast<float>(n));
  // The two critics write disjoint columns of grad_action_.
  const auto through = [&](nn::Mlp<float>& critic, const std::vector<Eigen::Index>& columns) {
    if (columns.empty())
      return;
    const auto count = static_cast<Eigen::Index>(columns.size());
    const auto grad_input = critic.backward_columns(grad_min_q_.leftCols(count), columns);
    // Element by element: Eigen's copy of each column's tail of act_dim_ floats cost more in
    // setting up the blocks than in copying.
    for (Eigen::Index c = 0; c < count; ++c) {
      const float* from = grad_input.col(c).data() + obs_dim_ + latent_dim_;
      float* to = grad_action_.col(columns[static_cast<std::size_t>(c)]).data();
      for (int i = 0; i < act_dim_; ++i)
        to[i] = from[i];
    }
  };
  pool_.run([&] { through(critics_.q1(), q1_smaller_); },
            [&] { through(critics_.q2(), q2_smaller_); });
  entropy_ = -log_prob_.mean();

  actor_opt_.zero_grad();
  grad_log_prob_.setConstant(n, alpha / static_cast<float>(n));
  policy_.backward(grad_action_, grad_log_prob_, grad_mean_, grad_log_std_);
  // Through the soft bound of log std: d/dx [lo + (hi-lo)(tanh x + 1)/2] = (hi-lo)/2 (1 - tanh^2).
  const auto lo = static_cast<float>(options_.log_std_min);
  const auto hi = static_cast<float>(options_.log_std_max);
  grad_head_.resize(2 * act_dim_, n);
  grad_head_.topRows(act_dim_) = grad_mean_;
  log_std_slope_ = head_->bottomRows(act_dim_);  // contiguous, for a vectorized tanh
  log_std_slope_.array() = 1.0f - log_std_slope_.array().tanh().square();
  grad_head_.bottomRows(act_dim_).array() =
      grad_log_std_.array() * 0.5f * (hi - lo) * log_std_slope_.array();
  actor_.backward(grad_head_, {.need_input_grad = false});
  // The actor's step in two halves of its values, then the critics' Polyak averaging (the
  // critics are final for this update). Each thread keeps the networks it always works on
  // (critic 1 and its target on the calling thread, critic 2 and its target on the worker) in
  // its own cache. Run whole on the caller beside the Polyak updates, the actor's step was the
  // slower piece: it rewrote parameters the worker had read (actor inference, the input
  // gradient), each such cache line a transfer between the cores.
  const auto tau = static_cast<float>(options_.tau);
  actor_opt_.step(&pool_);
  critics_.polyak(tau);

  if (options_.tune_alpha) {
    // loss = -log_alpha * mean(log pi + target_entropy): d/dlog_alpha = -mean(...).
    alpha_opt_.zero_grad();
    log_alpha_.grad(0, 0) = -static_cast<float>(log_prob_.mean() + options_.target_entropy);
    alpha_opt_.step();
  }
}

MetricsView Sac::update(const TransitionBatch& batch, Rng& rng) {
  nn::check_transition_batch(batch, kName, obs_dim_, act_dim_, latent_dim_);
  const Eigen::Index n = batch.size();
  const double lr_scale = nn::apply_lr_schedule<float>(options_.lr_schedule, updates_,
                                                       {{&actor_opt_, options_.actor_lr},
                                                        {&critics_.optimizer(), options_.critic_lr},
                                                        {&alpha_opt_, options_.alpha_lr}});
  nn::stack_rows(batch.observations, batch.latents, state_);
  // z belongs to the episode, so s' shares the latent of s.
  nn::stack_rows(batch.next_observations, batch.latents, next_state_);
  unit_actions_.resize(act_dim_, n);
  scaler_.to_unit(batch.actions, unit_actions_);
  nn::standard_normal(rng, act_dim_, n, next_eps_);
  nn::standard_normal(rng, act_dim_, n, eps_);
  sample_actions();
  update_critics(batch);
  update_actor_and_alpha();
  ++updates_;
  metrics_[0].value = critic_loss_;
  metrics_[1].value = actor_loss_;
  metrics_[2].value = alpha();
  metrics_[3].value = entropy_;
  metrics_[4].value = critics_.q_mean();
  if (options_.lr_schedule.linear)
    metrics_.back().value = lr_scale;
  return metrics_;
}

std::vector<nn::ParameterGroup> Sac::groups() const {
  auto& self = const_cast<Sac&>(*this);
  std::vector<nn::ParameterGroup> all{{"actor", self.actor_.parameters()}};
  for (auto& g : self.critics_.groups())
    all.push_back(std::move(g));
  all.push_back({"alpha", {&self.log_alpha_}});
  return all;
}

void Sac::save(std::ostream& out) const {
  nn::ArchiveWriter w;
  nn::write_agent_header(w, "sac", sizes(), updates_);
  for (const auto& g : groups())
    nn::save_parameters(w, g.params, g.prefix);
  actor_opt_.save(w, "actor.adam");
  critics_.optimizer().save(w, "critic.adam");
  alpha_opt_.save(w, "alpha.adam");
  w.write(out);
}

void Sac::load(std::istream& in) {
  const nn::ArchiveReader r = nn::ArchiveReader::read(in, "sac agent state");
  nn::check_agent_sizes(r, "sac", sizes());
  // Everything is checked before anything changes (Adam::load checks its own records first;
  // a failure there leaves the parameters loaded, so check the optimizers up front too).
  std::string problems = nn::check_update_count(r, "sac");
  problems += actor_opt_.check(r, "actor.adam");
  problems += critics_.optimizer().check(r, "critic.adam");
  problems += alpha_opt_.check(r, "alpha.adam");
  if (!problems.empty()) {
    throw Error(r.source() + ": the saved sac agent does not match this configuration:" + problems);
  }
  nn::load_parameter_groups(r, groups(), "sac agent");
  actor_opt_.load(r, "actor.adam");
  critics_.optimizer().load(r, "critic.adam");
  alpha_opt_.load(r, "alpha.adam");
  updates_ = r.integer("sac.updates");
}

}  // namespace bcpo::sac
