#pragma once
// Pieces shared by the learning plugins, agents and encoders: mapping actions between the
// environment's box and the policy's [-1, 1], stacking [s, z] (and [s, z, a]) inputs, the shape
// check of an agent's batch, the size records a saved state begins with, and checked loading of
// several parameter groups as one all-or-nothing step.
#include <cmath>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "bcpo/batch.hpp"
#include "bcpo/error.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/nn/tensor.hpp"
#include "bcpo/spaces.hpp"

namespace bcpo::nn {

// Affine map between a bounded action box and [-1, 1]^n.
class ActionScaler {
 public:
  ActionScaler() = default;
  explicit ActionScaler(const BoxSpace& space, const std::string& agent) {
    if (space.dim() == 0 || !space.bounded()) {
      throw Error(agent +
                  ": needs a bounded, non-empty action space (the policy is tanh-squashed)");
    }
    const Eigen::Index n = static_cast<Eigen::Index>(space.dim());
    center_.resize(n);
    half_range_.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      center_[i] = 0.5f * (space.high[i] + space.low[i]);
      half_range_[i] = 0.5f * (space.high[i] - space.low[i]);
    }
  }
  Eigen::Index dim() const { return center_.size(); }
  // [-1, 1] -> the environment's box.
  void to_env(const Eigen::Ref<const Eigen::VectorXf>& unit, std::span<float> out) const {
    for (Eigen::Index i = 0; i < dim(); ++i)
      out[i] = center_[i] + half_range_[i] * unit[i];
  }
  // The environment's box -> [-1, 1], for a batch (one column per sample).
  template <typename In, typename Out>
  void to_unit(const In& env_actions, Out&& unit) const {
    unit = (env_actions.colwise() - center_).array().colwise() / half_range_.array();
  }

 private:
  Eigen::VectorXf center_, half_range_;
};

// out = [top; bottom] (rows stacked), resized as needed.
template <typename A, typename B>
void stack_rows(const A& top, const B& bottom, Matrix<float>& out) {
  out.resize(top.rows() + bottom.rows(), top.cols());
  copy_rows_into(top, out, 0);
  if (bottom.rows() > 0)
    copy_rows_into(bottom, out, top.rows());
}

// Throws naming `agent` and every shape when a batch does not fit an agent of these sizes.
inline void check_transition_batch(const TransitionBatch& batch, const std::string& agent,
                                   Eigen::Index observation_dim, Eigen::Index action_dim,
                                   Eigen::Index latent_dim) {
  const Eigen::Index n = batch.size();
  if (n >= 1 && batch.observations.rows() == observation_dim &&
      batch.actions.rows() == action_dim && batch.actions.cols() == n &&
      batch.next_observations.rows() == observation_dim && batch.next_observations.cols() == n &&
      batch.rewards.size() == n && batch.terminated.size() == n &&
      batch.latents.rows() == latent_dim && batch.latents.cols() == n)
    return;
  const auto shape = [](const auto& m) {
    return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
  };
  throw Error(agent + ": update() batch has the wrong shapes (observations " +
              std::to_string(batch.observations.rows()) + "x" + std::to_string(n) +
              ", next observations " + shape(batch.next_observations) + ", actions " +
              shape(batch.actions) + ", rewards " + std::to_string(batch.rewards.size()) +
              ", terminated " + std::to_string(batch.terminated.size()) + ", latents " +
              shape(batch.latents) + "; expected " + std::to_string(observation_dim) + ", " +
              std::to_string(action_dim) + " and " + std::to_string(latent_dim) + " rows)");
}

// Checks every named group before loading any, so a mismatch changes nothing.
struct ParameterGroup {
  std::string prefix;
  ParameterList<float> params;
};

inline void load_parameter_groups(const ArchiveReader& in,
                                  const std::vector<ParameterGroup>& groups,
                                  const std::string& what) {
  std::string problems;
  for (const auto& g : groups) {
    for (const auto* p : g.params) {
      const std::string why =
          in.check(g.prefix + "." + p->name, kFloat32Record, p->value.rows(), p->value.cols());
      if (!why.empty())
        problems += "\n  " + why;
    }
  }
  if (!problems.empty()) {
    throw Error(in.source() + ": the saved " + what +
                " does not match this configuration:" + problems);
  }
  for (const auto& g : groups)
    load_parameters(in, g.params, g.prefix);
}

// The records an agent state begins with: `<agent>.observation_dim`, `.latent_dim`,
// `.action_dim` and `.updates`.
struct AgentSizes {
  std::int64_t observation_dim, latent_dim, action_dim;
};

inline void write_agent_header(ArchiveWriter& out, const std::string& agent,
                               const AgentSizes& sizes, std::int64_t updates) {
  out.add_integer(agent + ".observation_dim", sizes.observation_dim);
  out.add_integer(agent + ".latent_dim", sizes.latent_dim);
  out.add_integer(agent + ".action_dim", sizes.action_dim);
  out.add_integer(agent + ".updates", updates);
}

// Throws naming the first size that differs from this agent's (a state saved for another task
// or encoder), or that is missing or not an integer.
inline void check_agent_sizes(const ArchiveReader& in, const std::string& agent,
                              const AgentSizes& sizes) {
  for (const auto& [name, expected] :
       {std::pair{".observation_dim", sizes.observation_dim},
        std::pair{".latent_dim", sizes.latent_dim}, std::pair{".action_dim", sizes.action_dim}}) {
    const std::string key = agent + name;
    if (!in.check(key, kInt64Record, 1, 1).empty() || in.integer(key) != expected) {
      throw Error(agent + " agent state: '" + key + "' is " +
                  (in.has(key) ? std::to_string(in.integer(key)) : "missing") +
                  ", this agent has " + std::to_string(expected));
    }
  }
}

// "" if `<owner>.updates` (an agent's or an encoder's) is a non-negative int64, else a problem
// line ("\n  ...") to report together with the optimizers' checks, before anything is loaded.
inline std::string check_update_count(const ArchiveReader& in, const std::string& owner) {
  const std::string key = owner + ".updates";
  const std::string why = in.check(key, kInt64Record, 1, 1);
  if (!why.empty())
    return "\n  " + why;
  if (in.integer(key) < 0)
    return "\n  negative update count in '" + key + "'";
  return "";
}

// Checks integer records `key` == expected; returns the problems ("" when fine).
inline std::string check_integer_record(const ArchiveReader& r, const std::string& key,
                                        std::int64_t expected) {
  const std::string why = r.check(key, kInt64Record, 1, 1);
  if (!why.empty())
    return "\n  " + why;
  if (r.integer(key) != expected) {
    return "\n  '" + key + "' is " + std::to_string(r.integer(key)) + ", this encoder has " +
           std::to_string(expected);
  }
  return "";
}

// The records a window encoder's state begins with: `<encoder>.observation_dim`, `.action_dim`,
// `.latent_dim` and `.window` (its own records and `.updates` follow).
struct EncoderSizes {
  std::int64_t observation_dim, action_dim, latent_dim, window;
};

inline void write_encoder_sizes(ArchiveWriter& out, const std::string& encoder,
                                const EncoderSizes& sizes) {
  out.add_integer(encoder + ".observation_dim", sizes.observation_dim);
  out.add_integer(encoder + ".action_dim", sizes.action_dim);
  out.add_integer(encoder + ".latent_dim", sizes.latent_dim);
  out.add_integer(encoder + ".window", sizes.window);
}

// The problem lines of every size that differs from this encoder's (a state saved for another
// task or window), or that is missing; "" when all match.
inline std::string check_encoder_sizes(const ArchiveReader& in, const std::string& encoder,
                                       const EncoderSizes& sizes) {
  return check_integer_record(in, encoder + ".observation_dim", sizes.observation_dim) +
         check_integer_record(in, encoder + ".action_dim", sizes.action_dim) +
         check_integer_record(in, encoder + ".latent_dim", sizes.latent_dim) +
         check_integer_record(in, encoder + ".window", sizes.window);
}

// Throws naming the loss and the update when a loss is not finite.
inline void check_finite(double value, const char* loss, const std::string& agent,
                         std::int64_t update) {
  if (!std::isfinite(value)) {
    throw Error(agent + ": " + loss + " became " + std::to_string(value) + " at update " +
                std::to_string(update) +
                " (diverged: lower the learning rate, or check rewards and observations)");
  }
}

}  // namespace bcpo::nn
