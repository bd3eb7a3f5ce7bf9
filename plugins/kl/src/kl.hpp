#pragma once
// The variational-information-bottleneck encoder of BCPO: q(z | O_k) a Gaussian from an MLP over
// the window and its mask, I(Z; O) bounded by KL(q || N(0, I)), I(C; Z) through a Gaussian
// decoder trained jointly. L_IB = mean_b w_b (beta KL_b + NLL_b).
#include <cstdint>
#include <string>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/nn/learner_tools.hpp"
#include "bcpo/nn/window_encoder.hpp"
#include "bcpo/parallel.hpp"
#include "window_standardizer.hpp"

namespace bcpo::kl {

enum class DecoderTarget { context, next_state };

struct KlOptions {
  nn::WindowEncoderOptions encoder;
  DecoderTarget target = DecoderTarget::context;
  nn::MlpSpec decoder;  // input/output sizes are filled in by the encoder
  bool normalize_windows = false;
  bool next_state_delta = false;  // encoder.window_next_state: delta
};

ConfigSchema config_schema();
KlOptions options_from_config(const ConfigSection& section);

class KlEncoder final : public Encoder {
 public:
  KlEncoder(const KlOptions& options, const EncoderArgs& args);
  KlEncoder(const KlEncoder&) = delete;
  KlEncoder& operator=(const KlEncoder&) = delete;

  int latent_dim() const override { return net_.latent_dim(); }
  int window_length() const override { return net_.window(); }
  bool trainable() const override { return true; }
  bool uses_true_context() const override { return false; }

  void encode(const WindowBatch& windows, const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override;
  EncoderUpdate update(const EncoderBatch& batch, double beta, Rng& rng) override;
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  std::int64_t update_count() const { return updates_; }
  nn::Mlp<float>& decoder() { return decoder_; }

 private:
  using MatrixF = nn::Matrix<float>;
  using VectorF = nn::Vector<float>;
  void check_batch(const EncoderBatch& batch) const;
  // The windows as the network reads them: `windows` itself, or its deltas and/or standardized
  // copy (after folding them into the statistics when `observe`).
  const WindowBatch& prepared(const WindowBatch& windows, bool observe);
  std::vector<nn::ParameterGroup> groups() const;
  nn::EncoderSizes sizes() const { return {obs_dim_, act_dim_, net_.latent_dim(), net_.window()}; }

  KlOptions options_;
  int obs_dim_, act_dim_, context_dim_, target_dim_;
  nn::WindowNetwork net_;
  nn::Mlp<float> decoder_;
  nn::Adam<float> opt_;
  WorkerPool pool_;  // the networks' and the optimizer's (EncoderArgs::threads)
  std::int64_t updates_ = 0;
  WindowStandardizer standardizer_;  // encoder.normalize_windows
  WindowBatch deltas_, standardized_;

  MatrixF input_, mu_, log_std_, eps_, z_, dec_in_, dec_mean_, dec_log_std_, target_, grad_mu_,
      grad_log_std_, grad_dec_mean_, grad_dec_log_std_, grad_dec_head_, grad_z_;
  VectorF kl_, grad_kl_;
  nn::CentroidMiEstimator estimator_;
  std::vector<Metric> metrics_;
};

}  // namespace bcpo::kl
