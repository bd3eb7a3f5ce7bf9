#pragma once
// Twin critics with Polyak-averaged targets (Fujimoto et al. 2018), as SAC and TD3 both use them:
// Q1 and Q2 regress on one target y, which the agent computes from the targets' min Q'(s', a')
// (SAC subtracts its entropy term, TD3 does not); one Adam over both critics. Each network keeps
// to one thread of the agent's pool (Q1 and its target on the calling thread, Q2 and its target
// on the worker), so no critic's values move between the cores' caches.
#include <cstdint>
#include <string>
#include <vector>

#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/mlp.hpp"
#include "bcpo/nn/optim.hpp"
#include "bcpo/parallel.hpp"
#include "bcpo/rng.hpp"

namespace bcpo::nn {

class TwinCritic {
 public:
  // The critics' initial weights come from Rng::derive(seed, q1_stream) and (seed, q2_stream);
  // the targets start as copies. `pool` (may be null) splits their products and runs the two
  // critics side by side; it must outlive this object.
  TwinCritic(const MlpSpec& spec, std::uint64_t seed, const char* q1_stream, const char* q2_stream,
             const AdamOptions& optimizer, WorkerPool* pool)
      : pool_(pool),
        q1_(make_net(spec, Rng::derive(seed, q1_stream), "q1")),
        q2_(make_net(spec, Rng::derive(seed, q2_stream), "q2")),
        q1_target_(make_net(spec, Rng(0), "q1")),  // overwritten by copies below
        q2_target_(make_net(spec, Rng(0), "q2")),
        optimizer_(both(q1_, q2_), optimizer),
        q1_params_(q1_.parameters()),
        q2_params_(q2_.parameters()),
        q1_target_params_(q1_target_.parameters()),
        q2_target_params_(q2_target_.parameters()) {
    copy_parameters(q1_params_, q1_target_params_);
    copy_parameters(q2_params_, q2_target_params_);
    for (auto* net : {&q1_, &q2_, &q1_target_, &q2_target_})
      net->set_pool(pool_);
  }
  // The optimizer points into the networks: not copyable or movable.
  TwinCritic(const TwinCritic&) = delete;
  TwinCritic& operator=(const TwinCritic&) = delete;

  // Q1'(s', a') and Q2'(s', a') of the targets at `next_input` ([s', z, a'] columns).
  void target_values(const Matrix<float>& next_input) {
    run([&] { q1_target_.infer(next_input, q1_next_); },
        [&] { q2_target_.infer(next_input, q2_next_); });
  }
  const Matrix<float>& q1_next() const { return q1_next_; }
  const Matrix<float>& q2_next() const { return q2_next_; }

  // One step of both critics on loss = mean (Q1 - y)^2 + mean (Q2 - y)^2 at `input`
  // ([s, z, a] columns), y = `target` (1 x B). Returns the loss; throws naming `agent` and the
  // update when it is not finite.
  double fit(const Matrix<float>& input, const Matrix<float>& target, const std::string& agent,
             std::int64_t update) {
    double loss1 = 0, loss2 = 0;
    run(
        [&] {
          zero_grad(q1_params_);
          loss1 = fit_one(q1_, input, target, grad_q1_, &q_mean_);
        },
        [&] {
          zero_grad(q2_params_);
          loss2 = fit_one(q2_, input, target, grad_q2_, nullptr);
        });
    const double loss = loss1 + loss2;
    check_finite(loss, "critic loss", agent, update);
    optimizer_.step(pool_);
    return loss;
  }
  // The mean Q1 of the last fit's batch (the agents' `q` metric).
  double q_mean() const { return q_mean_; }

  // target <- tau * critic + (1 - tau) * target, for each critic.
  void polyak_first(float tau) { polyak_update(q1_params_, q1_target_params_, tau); }
  void polyak_second(float tau) { polyak_update(q2_params_, q2_target_params_, tau); }
  void polyak(float tau) {
    run([&] { polyak_first(tau); }, [&] { polyak_second(tau); });
  }

  Mlp<float>& q1() { return q1_; }
  Mlp<float>& q2() { return q2_; }
  Mlp<float>& q1_target() { return q1_target_; }
  Mlp<float>& q2_target() { return q2_target_; }
  Adam<float>& optimizer() { return optimizer_; }
  const Adam<float>& optimizer() const { return optimizer_; }

  // Their parameter groups for an agent's state, in the order q1, q2, q1_target, q2_target.
  std::vector<ParameterGroup> groups() {
    return {{"q1", q1_.parameters()},
            {"q2", q2_.parameters()},
            {"q1_target", q1_target_.parameters()},
            {"q2_target", q2_target_.parameters()}};
  }

 private:
  static Mlp<float> make_net(const MlpSpec& spec, Rng rng, const std::string& name) {
    return Mlp<float>(spec, rng, name);
  }
  static ParameterList<float> both(Mlp<float>& a, Mlp<float>& b) {
    ParameterList<float> p = a.parameters();
    for (auto* x : b.parameters())
      p.push_back(x);
    return p;
  }
  // Accumulates `critic`'s gradients of mean (Q - y)^2; returns it (and the mean Q, if asked).
  static double fit_one(Mlp<float>& critic, const Matrix<float>& input, const Matrix<float>& target,
                        Matrix<float>& grad, double* q_mean) {
    const auto n = static_cast<float>(target.cols());
    const Matrix<float>& q = critic.forward(input);
    grad = (2.0f / n) * (q - target);
    const double loss = (q - target).squaredNorm() / static_cast<double>(n);
    if (q_mean != nullptr)
      *q_mean = q.mean();
    critic.backward(grad, {.need_input_grad = false});
    return loss;
  }
  template <class A, class B>
  void run(A&& first, B&& second) {
    if (pool_ != nullptr) {
      pool_->run(first, second);
    } else {
      first();
      second();
    }
  }

  WorkerPool* pool_;
  Mlp<float> q1_, q2_, q1_target_, q2_target_;
  Adam<float> optimizer_;
  ParameterList<float> q1_params_, q2_params_, q1_target_params_, q2_target_params_;
  Matrix<float> q1_next_, q2_next_, grad_q1_, grad_q2_;
  double q_mean_ = 0;
};

}  // namespace bcpo::nn
