#pragma once
// Adam (PyTorch's update, with bias correction), global-norm gradient clipping, Polyak averaging.
#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>

#include "bcpo/config.hpp"
#include "bcpo/export.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/nn/tensor.hpp"
#include "bcpo/parallel.hpp"

namespace bcpo::nn {

struct AdamOptions {
  double lr = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double max_grad_norm = 0.0;  // > 0: clip the global gradient norm to this before each step
};

// An agent's learning-rate schedule (the keys `lr_schedule` and `lr_final`): constant, or
// linear from the configured rates down to `final_fraction` of them at `horizon` updates (the
// run's planned updates, AgentArgs::planned_updates), flat after. Lowering the rates toward
// the end keeps the last updates from moving the policy the run ends with by as much as the
// early ones (docs/results.md, "The main job, over seeds").
struct BCPO_API LrSchedule {
  bool linear = false;
  double final_fraction = 0.1;
  std::int64_t horizon = 0;
  // The factor of the configured rates for the update after `updates` updates.
  double scale(std::int64_t updates) const;
};
// Declares `lr_schedule` (constant | linear, default constant) and `lr_final`.
BCPO_API void declare_lr_schedule_keys(ConfigSchema& schema);
// A linear schedule with no planned updates (0: the caller did not say, as in a benchmark) is a
// config error naming `lr_schedule`.
BCPO_API LrSchedule lr_schedule_from_config(const ConfigSection& section,
                                            std::int64_t planned_updates);

template <typename T>
class BCPO_API Adam {
 public:
  // Throws bcpo::Error naming the option when lr <= 0, a beta outside [0, 1), eps <= 0 or
  // max_grad_norm < 0.
  Adam(ParameterList<T> params, AdamOptions options);

  // One update from the accumulated gradients; returns the global gradient norm before
  // clipping when clipping is on (0 otherwise). Does not zero the gradients. With a pool, the
  // parameters are split in two halves of about equal size, one per thread: each parameter's
  // update is the same arithmetic either way, so the result does not depend on the pool.
  T step(WorkerPool* pool = nullptr);
  // With two threads in `pool`, each reads every value once (nn::prefetch_values): after a
  // split step half the values were last written by the other core, and a forward pass on both
  // threads would fetch them in strided tiles, a line at a time. Call it before such a pass;
  // with one thread (or no pool) it does nothing.
  void prefetch_values(WorkerPool* pool) const;
  void zero_grad() { nn::zero_grad(params_); }

  std::int64_t steps() const { return steps_; }
  const AdamOptions& options() const { return options_; }
  void set_lr(double lr);
  const ParameterList<T>& parameters() const { return params_; }

  // Moments and step count, under `prefix` (e.g. "actor.adam").
  void save(ArchiveWriter& out, const std::string& prefix) const;
  // What load() would refuse, without loading: "" when the records fit, else one line per
  // problem (each starting "\n  "). Lets an agent check every part of a state before it
  // changes any.
  std::string check(const ArchiveReader& in, const std::string& prefix) const;
  void load(const ArchiveReader& in, const std::string& prefix);

 private:
  // Values [begin, end) of the parameters taken in order as one flat array.
  void update(Eigen::Index begin, Eigen::Index end, T step_size, T inv_sqrt_bc2);

  ParameterList<T> params_;
  AdamOptions options_;
  Eigen::Index total_values_ = 0;
  Eigen::Index split_value_ = 0;  // the threads' halves: values [0, split) and [split, total)
  std::vector<Matrix<T>> m_, v_;
  std::int64_t steps_ = 0;
};

// Sets each optimizer's rate to its configured one (the pair's second) times the schedule's
// factor for the update after `updates` updates, and returns that factor; a constant schedule
// leaves the rates alone and returns 1.
template <typename T>
double apply_lr_schedule(const LrSchedule& schedule, std::int64_t updates,
                         std::initializer_list<std::pair<Adam<T>*, double>> optimizers) {
  if (!schedule.linear)
    return 1.0;
  const double scale = schedule.scale(updates);
  for (const auto& [optimizer, configured] : optimizers)
    optimizer->set_lr(configured * scale);
  return scale;
}

// sqrt of the sum of squared gradients over all parameters.
template <typename T>
T global_grad_norm(const ParameterList<T>& params);
// Scales the gradients so that their global norm is at most max_norm (PyTorch's
// clip_grad_norm_); returns the norm before clipping.
template <typename T>
T clip_grad_norm(const ParameterList<T>& params, T max_norm);
// target <- (1 - tau) target + tau source, parameter by parameter (shapes must match).
template <typename T>
void polyak_update(const ParameterList<T>& source, const ParameterList<T>& target, T tau);
// target <- source.
template <typename T>
void copy_parameters(const ParameterList<T>& source, const ParameterList<T>& target);

}  // namespace bcpo::nn
