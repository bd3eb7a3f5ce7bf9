#include "td3.hpp"

#include <cmath>
#include <istream>
#include <ostream>
#include <string>

#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"

namespace bcpo::td3 {

namespace {
constexpr const char* kName = "td3";
using nn::kFloat32Record;
using nn::kInt64Record;

nn::MlpSpec sized(nn::MlpSpec spec, Eigen::Index in, Eigen::Index out) {
  spec.input_dim = in;
  spec.output_dim = out;
  return spec;
}

nn::Mlp<float> make_net(const nn::MlpSpec& spec, std::uint64_t seed, const char* tag,
                        const std::string& name) {
  Rng rng = Rng::derive(seed, tag);
  return nn::Mlp<float>(spec, rng, name);
}

}  // namespace

ConfigSchema config_schema() {
  ConfigSchema s;
  s.number("gamma", 0.99, "discount factor").greater_than(0).at_most(1);
  s.number("tau", 0.005, "Polyak factor of the target networks").greater_than(0).at_most(1);
  s.number("lr", 3e-4, "learning rate of actor and critics").greater_than(0);
  s.optional("actor_lr", ParamType::number, "actor learning rate (default lr)").greater_than(0);
  s.optional("critic_lr", ParamType::number, "critic learning rate (default lr)").greater_than(0);
  nn::declare_lr_schedule_keys(s);
  s.integer("policy_delay", 2, "update the actor and the targets every this many updates")
      .at_least(1);
  s.number("policy_noise", 0.2, "std of the target policy smoothing noise (unit action box)")
      .at_least(0);
  s.number("noise_clip", 0.5, "clip of the target policy smoothing noise").at_least(0);
  s.number("exploration_noise", 0.1, "std of the acting noise (unit action box)").at_least(0);
  s.number("max_grad_norm", 0.0, "clip the actor's and the critics' gradient norm (0: off)")
      .at_least(0);
  nn::declare_mlp_keys(s, "actor_", {256, 256}, nn::Norm::none, nn::Activation::relu, "actor");
  nn::declare_mlp_keys(s, "critic_", {256, 256}, nn::Norm::none, nn::Activation::relu, "critics");
  return s;
}

Td3Options options_from_config(const ConfigSection& c, const AgentArgs& args) {
  Td3Options o;
  o.gamma = c.number("gamma");
  o.tau = c.number("tau");
  const double lr = c.number("lr");
  o.actor_lr = c.has("actor_lr") ? c.number("actor_lr") : lr;
  o.critic_lr = c.has("critic_lr") ? c.number("critic_lr") : lr;
  o.lr_schedule = nn::lr_schedule_from_config(c, args.planned_updates);
  o.policy_delay = c.integer("policy_delay");
  o.policy_noise = c.number("policy_noise");
  o.noise_clip = c.number("noise_clip");
  o.exploration_noise = c.number("exploration_noise");
  o.max_grad_norm = c.number("max_grad_norm");
  const auto in = args.observation_dim + args.latent_dim;
  const auto act = static_cast<Eigen::Index>(args.action_space.dim());
  o.actor = nn::MlpSpec::from_config(c, "actor_", in, act);
  o.actor.output_activation = nn::Activation::tanh;
  o.critic = nn::MlpSpec::from_config(c, "critic_", in + act, 1);
  return o;
}

Td3::Td3(const Td3Options& o, const AgentArgs& args)
    : options_(o),
      obs_dim_(args.observation_dim),
      latent_dim_(args.latent_dim),
      act_dim_(static_cast<int>(args.action_space.dim())),
      scaler_(args.action_space, kName),
      pool_(args.threads),
      actor_(make_net(sized(o.actor, obs_dim_ + latent_dim_, act_dim_), args.seed, "td3-actor",
                      "actor")),
      actor_target_(make_net(actor_.spec(), 0, "td3-copy", "actor")),  // overwritten below
      critics_(sized(o.critic, obs_dim_ + latent_dim_ + act_dim_, 1), args.seed, "td3-q1", "td3-q2",
               {.lr = o.critic_lr, .max_grad_norm = o.max_grad_norm}, &pool_),
      actor_opt_(actor_.parameters(), {.lr = o.actor_lr, .max_grad_norm = o.max_grad_norm}),
      actor_params_(actor_.parameters()),
      actor_target_params_(actor_target_.parameters()) {
  if (obs_dim_ < 1 || latent_dim_ < 0)
    throw Error("td3: bad observation or latent size");
  if (!(o.gamma > 0 && o.gamma <= 1))
    throw Error("td3: gamma must be in (0, 1]");
  if (!(o.tau > 0 && o.tau <= 1))
    throw Error("td3: tau must be in (0, 1]");
  if (o.policy_delay < 1)
    throw Error("td3: policy_delay must be >= 1");
  if (!(o.policy_noise >= 0 && o.noise_clip >= 0 && o.exploration_noise >= 0)) {
    throw Error("td3: policy_noise, noise_clip and exploration_noise must be >= 0");
  }
  if (o.actor.output_activation != nn::Activation::tanh) {
    throw Error("td3: the actor needs a tanh output (actions live in [-1, 1])");
  }
  nn::copy_parameters(actor_.parameters(), actor_target_.parameters());
  // Every network splits its products over the pool where no bit changes (layers.hpp); the
  // critics were given it.
  for (auto* net : {&actor_, &actor_target_})
    net->set_pool(&pool_);
  metrics_ = {{"critic_loss", 0}, {"actor_loss", 0}, {"q", 0}};
  // A scheduled run logs the factor of its rates (a metrics.csv column).
  if (options_.lr_schedule.linear)
    metrics_.push_back({"lr_scale", 0});
}

void Td3::act(std::span<const float> observation, std::span<const float> latent, bool deterministic,
              Rng& rng, std::span<float> action) {
  if (observation.size() != static_cast<std::size_t>(obs_dim_) ||
      latent.size() != static_cast<std::size_t>(latent_dim_) ||
      action.size() != static_cast<std::size_t>(act_dim_)) {
    throw Error("td3: act() got observation/latent/action of sizes " +
                std::to_string(observation.size()) + "/" + std::to_string(latent.size()) + "/" +
                std::to_string(action.size()) + ", expected " + std::to_string(obs_dim_) + "/" +
                std::to_string(latent_dim_) + "/" + std::to_string(act_dim_));
  }
  act_input_.resize(obs_dim_ + latent_dim_, 1);
  for (int i = 0; i < obs_dim_; ++i)
    act_input_(i, 0) = observation[i];
  for (int i = 0; i < latent_dim_; ++i)
    act_input_(obs_dim_ + i, 0) = latent[i];
  actor_.infer(act_input_, act_unit_);
  if (!deterministic) {
    // a = clip(pi(s) + N(0, exploration_noise), -1, 1) in the unit box.
    nn::standard_normal(rng, act_dim_, 1, act_noise_);
    const auto sigma = static_cast<float>(options_.exploration_noise);
    act_unit_.array() =
        (act_unit_.array() + sigma * act_noise_.array()).cwiseMax(-1.f).cwiseMin(1.f);
  }
  scaler_.to_env(act_unit_.col(0), action);
}

// Target policy smoothing, a' = clip(pi'(s') + clip(noise, -c, c), -1, 1), from noise_ drawn by
// update(); on an actor step, beside it, the actor's forward pass pi(s): the actor does not change
// before its own step, and it is another network than the target actor. The forward pass stays
// on the calling thread, where the actor's backward pass reads its caches.
void Td3::target_actions(bool actor_step) {
  const auto sigma = static_cast<float>(options_.policy_noise);
  const auto clip = static_cast<float>(options_.noise_clip);
  const auto smoothed_target = [&] {
    actor_target_.infer(next_state_, next_action_);
    next_action_.array() =
        (next_action_.array() + (sigma * noise_.array()).cwiseMax(-clip).cwiseMin(clip))
            .cwiseMax(-1.f)
            .cwiseMin(1.f);
    nn::stack_rows(next_state_, next_action_, next_critic_input_);
  };
  if (actor_step) {
    pool_.run([&] { nn::stack_rows(state_, actor_.forward(state_), pi_critic_input_); },
              smoothed_target);
  } else {
    smoothed_target();
  }
}

void Td3::update_critics(const TransitionBatch& batch) {
  const Eigen::Index n = batch.size();
  const auto gamma = static_cast<float>(options_.gamma);
  critics_.target_values(next_critic_input_);
  // y = r + gamma (1 - terminated) min(Q1', Q2')(s', a'): truncation (terminated = 0) bootstraps.
  target_.resize(1, n);
  target_.array() = batch.rewards.transpose().array() +
                    gamma * (1.0f - batch.terminated.transpose().array()) *
                        critics_.q1_next().array().min(critics_.q2_next().array());
  // The two critics regress on it side by side.
  nn::stack_rows(state_, unit_actions_, critic_input_);
  critic_loss_ = critics_.fit(critic_input_, target_, kName, updates_);
}

void Td3::update_actor_and_targets() {
  const Eigen::Index n = state_.cols();
  // loss = -mean Q1(s, pi(s)), pi(s) from target_actions(); the gradient reaches the actor
  // through Q1's input only.
  nn::Mlp<float>& q1_net = critics_.q1();
  const MatrixF& q1 = q1_net.forward(pi_critic_input_);
  actor_loss_ = -static_cast<double>(q1.mean());
  nn::check_finite(actor_loss_, "actor loss", kName, updates_);
  grad_q_.setConstant(1, n, -1.0f / static_cast<float>(n));
  const nn::BackwardOptions input_only{.need_input_grad = true, .accumulate_param_grads = false};
  grad_action_ = q1_net.backward(grad_q_, input_only).bottomRows(act_dim_);
  actor_opt_.zero_grad();
  actor_.backward(grad_action_, {.need_input_grad = false});
  // The actor's step in two halves of its values (as SAC's: docs/performance.md), then its
  // target beside the critics' targets (the critics are final). Each thread keeps the networks
  // it always works on (critic 1 and its target on the calling thread, critic 2 and its target
  // on the worker) in its own cache.
  const auto tau = static_cast<float>(options_.tau);
  actor_opt_.step(&pool_);
  pool_.run(
      [&] {
        nn::polyak_update(actor_params_, actor_target_params_, tau);
        critics_.polyak_first(tau);
      },
      [&] { critics_.polyak_second(tau); });
}

MetricsView Td3::update(const TransitionBatch& batch, Rng& rng) {
  nn::check_transition_batch(batch, kName, obs_dim_, act_dim_, latent_dim_);
  const Eigen::Index n = batch.size();
  const double lr_scale = nn::apply_lr_schedule<float>(
      options_.lr_schedule, updates_,
      {{&actor_opt_, options_.actor_lr}, {&critics_.optimizer(), options_.critic_lr}});
  nn::stack_rows(batch.observations, batch.latents, state_);
  // z belongs to the episode, so s' shares the latent of s.
  nn::stack_rows(batch.next_observations, batch.latents, next_state_);
  unit_actions_.resize(act_dim_, n);
  scaler_.to_unit(batch.actions, unit_actions_);
  nn::standard_normal(rng, act_dim_, n, noise_);
  // Delayed policy updates: the actor and all targets move on every policy_delay-th update.
  const bool actor_step = (updates_ + 1) % options_.policy_delay == 0;
  target_actions(actor_step);
  update_critics(batch);
  if (actor_step)
    update_actor_and_targets();
  ++updates_;
  metrics_[0].value = critic_loss_;
  metrics_[1].value = actor_loss_;
  metrics_[2].value = critics_.q_mean();
  if (options_.lr_schedule.linear)
    metrics_.back().value = lr_scale;
  return metrics_;
}

std::vector<nn::ParameterGroup> Td3::groups() const {
  auto& self = const_cast<Td3&>(*this);
  std::vector<nn::ParameterGroup> groups{{"actor", self.actor_.parameters()},
                                         {"actor_target", self.actor_target_.parameters()}};
  for (auto& g : self.critics_.groups())
    groups.push_back(std::move(g));
  return groups;
}

void Td3::save(std::ostream& out) const {
  nn::ArchiveWriter w;
  nn::write_agent_header(w, "td3", sizes(), updates_);
  for (const auto& g : groups())
    nn::save_parameters(w, g.params, g.prefix);
  actor_opt_.save(w, "actor.adam");
  critics_.optimizer().save(w, "critic.adam");
  w.write(out);
}

void Td3::load(std::istream& in) {
  const nn::ArchiveReader r = nn::ArchiveReader::read(in, "td3 agent state");
  nn::check_agent_sizes(r, "td3", sizes());
  // Everything is checked before anything changes: the update count and the optimizer records
  // here, every parameter in load_parameter_groups.
  std::string problems = nn::check_update_count(r, "td3");
  problems += actor_opt_.check(r, "actor.adam");
  problems += critics_.optimizer().check(r, "critic.adam");
  if (!problems.empty()) {
    throw Error(r.source() + ": the saved td3 agent does not match this configuration:" + problems);
  }
  nn::load_parameter_groups(r, groups(), "td3 agent");
  actor_opt_.load(r, "actor.adam");
  critics_.optimizer().load(r, "critic.adam");
  updates_ = r.integer("td3.updates");
}

}  // namespace bcpo::td3
