#pragma once
// Pieces shared by the off-policy agents: mapping actions between the environment's box and the
// policy's [-1, 1], stacking [s, z] (and [s, z, a]) inputs, and checked loading of several
// parameter groups as one all-or-nothing step.
#include <cmath>
#include <span>
#include <string>
#include <utility>
#include <vector>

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

// "" if `<agent>.updates` is a non-negative int64, else a problem line ("\n  ...") to report
// together with the optimizers' checks, before anything is loaded.
inline std::string check_update_count(const ArchiveReader& in, const std::string& agent) {
  const std::string key = agent + ".updates";
  const std::string why = in.check(key, kInt64Record, 1, 1);
  if (!why.empty())
    return "\n  " + why;
  if (in.integer(key) < 0)
    return "\n  negative update count in '" + key + "'";
  return "";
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
