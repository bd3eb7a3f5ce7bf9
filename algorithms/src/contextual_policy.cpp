#include "bcpo/contextual_policy.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "bcpo/error.hpp"

namespace bcpo {

ContextualPolicy::ContextualPolicy(Agent* agent, Encoder* encoder, const ContextSpace& space,
                                   int observation_dim, int action_dim, const WindowPlan& plan)
    : agent_(agent),
      encoder_(encoder),
      space_(&space),
      observation_dim_(observation_dim),
      action_dim_(action_dim) {
  if (agent_ == nullptr)
    throw Error("ContextualPolicy: no agent");
  if (plan.start < 0)
    throw Error(fmt::format("ContextualPolicy: a window start of {} steps", plan.start));
  if (encoder_ != nullptr) {
    latent_dim_ = encoder_->latent_dim();
    window_ = encoder_->window_length();
    if (window_ > 0)
      window_start_ = plan.start;
  }
  if (plan.actions == WindowActions::probe) {
    if (window_ == 0) {
      throw Error(
          "train.window_actions: probe plays a probe sequence while the encoder's window fills; "
          "this run's encoder reads no window");
    }
    if (static_cast<int>(plan.action_bounds.dim()) != action_dim) {
      throw Error(fmt::format("ContextualPolicy: probe bounds of {} actions for {} actions",
                              plan.action_bounds.dim(), action_dim));
    }
    probe_ = true;
    probe_actions_ = ProbeActions(plan.probe_seed, plan.action_bounds, plan.probe_scale);
  }
  const Eigen::Index step_size = 2 * observation_dim_ + action_dim_;
  window_batch_.steps.setZero(window_ * step_size, 1);
  window_batch_.mask.setZero(window_, 1);
  context_.setZero(static_cast<Eigen::Index>(space.size()), 1);
  latent_.setZero(latent_dim_);
  eps_.setZero(latent_dim_);
}

void ContextualPolicy::begin(const Context& context, bool sample, Rng& rng) {
  sample_ = sample;
  recorded_ = 0;
  if (latent_dim_ == 0)
    return;
  if (sample_) {
    for (Eigen::Index i = 0; i < eps_.size(); ++i)
      eps_[i] = static_cast<float>(rng.normal());
  }
  window_batch_.steps.setZero();
  window_batch_.mask.setZero();
  space_->normalize_into(context, context_.data());
  refresh();
}

void ContextualPolicy::refresh() {
  encoder_->encode(window_batch_, context_, mean_, log_std_);
  if (mean_.rows() != latent_dim_ || mean_.cols() != 1) {
    throw Error("encoder returned a " + std::to_string(mean_.rows()) + "x" +
                std::to_string(mean_.cols()) + " mean for one window; its latent_dim() is " +
                std::to_string(latent_dim_));
  }
  latent_ = mean_.col(0);
  if (sample_)
    latent_.array() += log_std_.col(0).array().exp() * eps_.array();
}

void ContextualPolicy::pin_latent(std::span<const float> z) {
  if (static_cast<int>(z.size()) != latent_dim_) {
    throw Error("ContextualPolicy: a pinned latent of " + std::to_string(z.size()) +
                " values for a latent_dim of " + std::to_string(latent_dim_));
  }
  pinned_latent_ = Eigen::Map<const Eigen::VectorXf>(z.data(), static_cast<Eigen::Index>(z.size()));
  pinned_ = true;
}

void ContextualPolicy::act(std::span<const float> observation, bool deterministic, Rng& rng,
                           std::span<float> action) {
  if (probing()) {
    const std::span<const float> probe = probe_actions_.at(recorded_ - window_start_);
    std::copy(probe.begin(), probe.end(), action.begin());
    return;
  }
  const std::span<const float> z =
      pinned_ ? std::span<const float>(pinned_latent_.data(),
                                       static_cast<std::size_t>(pinned_latent_.size()))
              : latent();
  agent_->act(observation, z, deterministic, rng, action);
  // Checked here, where the agent is known to be the cause (the env would report it as its own
  // bad action).
  for (std::size_t i = 0; i < action.size(); ++i) {
    if (!std::isfinite(action[i])) {
      throw Error(
          fmt::format("the agent plugin's act() wrote action[{}] = {} (not finite)", i, action[i]));
    }
  }
}

void ContextualPolicy::record(std::span<const float> observation, std::span<const float> action,
                              std::span<const float> next_observation) {
  const int t = recorded_++ - window_start_;
  if (latent_dim_ == 0 || t < 0 || t >= window_)
    return;
  // The step's slot in the flattened window: (s, a, s').
  const Eigen::Index step_size = 2 * observation_dim_ + action_dim_;
  float* slot = window_batch_.steps.data() + t * step_size;
  std::copy(observation.begin(), observation.end(), slot);
  std::copy(action.begin(), action.end(), slot + observation_dim_);
  std::copy(next_observation.begin(), next_observation.end(),
            slot + observation_dim_ + action_dim_);
  window_batch_.mask(t, 0) = 1.0f;
  refresh();
}

}  // namespace bcpo
