#pragma once
// The contrastive-information-bottleneck encoder of BCPO: q(z | O_k) a Gaussian from an MLP over
// the window and its mask; I(C; Z) bounded below by InfoNCE between a window and a second window
// of the same context (the other samples of the batch are the negatives), I(Z; O) bounded above
// by KL(q || N(0, I)). L_IB = mean_b w_b (InfoNCE_b + beta KL_b).
#include <cstdint>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/window_encoder.hpp"
#include "bcpo/parallel.hpp"

namespace bcpo::infonce {

struct InfoNceOptions {
  nn::WindowEncoderOptions encoder;
  double temperature = 0.1;
  bool contrast_sample = true;  // contrast sampled z (true) or the means (false)
};

ConfigSchema config_schema();
InfoNceOptions options_from_config(const ConfigSection& section);

class InfoNceEncoder final : public Encoder {
 public:
  InfoNceEncoder(const InfoNceOptions& options, const EncoderArgs& args);
  InfoNceEncoder(const InfoNceEncoder&) = delete;
  InfoNceEncoder& operator=(const InfoNceEncoder&) = delete;

  int latent_dim() const override { return net_.latent_dim(); }
  int window_length() const override { return net_.window(); }
  bool trainable() const override { return true; }
  bool uses_true_context() const override { return false; }
  bool needs_positives() const override { return true; }

  void encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override;
  EncoderUpdate update(const EncoderBatch& batch, double beta, Rng& rng) override;
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  std::int64_t update_count() const { return updates_; }

 private:
  using MatrixF = nn::Matrix<float>;
  using VectorF = nn::Vector<float>;
  std::vector<nn::ParameterGroup> groups() const;
  nn::EncoderSizes sizes() const { return {obs_dim_, act_dim_, net_.latent_dim(), net_.window()}; }

  InfoNceOptions options_;
  int obs_dim_, act_dim_;
  nn::WindowNetwork net_;
  nn::Adam<float> opt_;
  WorkerPool pool_;  // the networks' and the optimizer's (EncoderArgs::threads)
  std::int64_t updates_ = 0;

  MatrixF input_, mu_, log_std_, eps_, z_, unit_, anchors_, positives_, grad_anchors_,
      grad_positives_, grad_unit_, grad_v_, grad_mu_, grad_log_std_, anchor_mu_;
  VectorF norms_, kl_, grad_kl_, weights2_;
  nn::CentroidMiEstimator estimator_;
  std::vector<Metric> metrics_;
};

}  // namespace bcpo::infonce
