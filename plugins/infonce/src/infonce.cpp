#include "infonce.hpp"

#include <cmath>
#include <istream>
#include <ostream>

#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"
#include "bcpo/nn/losses.hpp"

namespace bcpo::infonce {

namespace {
constexpr const char* kName = "infonce";
}

ConfigSchema config_schema() {
  ConfigSchema s;
  nn::declare_window_encoder_keys(s);
  s.number("temperature", 0.1, "InfoNCE temperature (logits are cosine similarities / it)")
      .greater_than(0);
  s.string("contrast_on", "sample",
           "what InfoNCE compares after L2 normalisation: reparameterized samples z or the means")
      .one_of({"sample", "mean"});
  return s;
}

InfoNceOptions options_from_config(const ConfigSection& c) {
  InfoNceOptions o;
  o.encoder = nn::window_encoder_options(c);
  o.temperature = c.number("temperature");
  o.contrast_sample = c.string("contrast_on") == "sample";
  return o;
}

InfoNceEncoder::InfoNceEncoder(const InfoNceOptions& o, const EncoderArgs& args)
    : options_(o),
      obs_dim_(args.observation_dim),
      act_dim_(args.action_dim),
      net_([&]() -> nn::WindowNetwork {
        Rng rng = Rng::derive(args.seed, "infonce-encoder");
        return nn::WindowNetwork(o.encoder, args.observation_dim, args.action_dim, rng, kName);
      }()),
      opt_(net_.mlp().parameters(), {.lr = o.encoder.lr, .max_grad_norm = o.encoder.max_grad_norm}),
      pool_(args.threads) {
  net_.mlp().set_pool(&pool_);
  if (!(o.temperature > 0))
    throw Error("infonce: temperature must be > 0");
  metrics_ = {{"loss", 0},
              {"kl", 0},
              {"infonce", 0},
              {"mi_estimate", 0},
              {"context_accuracy", 0},
              {"centroid_mi", 0},
              {"centroid_accuracy", 0}};
}

void InfoNceEncoder::encode(const WindowBatch& windows, const Eigen::MatrixXf& /*contexts*/,
                            Eigen::MatrixXf& mean, Eigen::MatrixXf& log_std) {
  net_.check(windows, "encode() windows");
  net_.infer(windows, mean, log_std);
}

EncoderUpdate InfoNceEncoder::update(const EncoderBatch& batch, double beta, Rng& rng) {
  nn::check_encoder_batch_common(batch, kName);
  const Eigen::Index n = batch.size();
  net_.check(batch.windows, "update() windows", n);
  net_.check(batch.positives, "update() positives (a second window of each sample's context)", n);
  if (!(std::isfinite(beta) && beta >= 0))
    throw Error("infonce: update() beta must be finite and >= 0, got " + std::to_string(beta));
  const int d = net_.latent_dim();
  opt_.zero_grad();
  opt_.prefetch_values(&pool_);  // the forward pass reads them on both threads

  // Anchors in columns [0, n), positives in [n, 2n): one pass through the encoder.
  input_.resize(net_.input_rows(), 2 * n);
  net_.fill_input(batch.windows, input_, 0);
  net_.fill_input(batch.positives, input_, n);
  net_.forward(input_, mu_, log_std_);
  if (options_.contrast_sample) {
    nn::standard_normal(rng, d, 2 * n, eps_);
    nn::gaussian_rsample(mu_, log_std_, eps_, z_);
  } else {
    z_ = mu_;
  }
  nn::normalize_columns(z_, unit_, norms_);
  anchors_ = unit_.leftCols(n);
  positives_ = unit_.rightCols(n);
  float accuracy = 0;
  const double nce =
      nn::info_nce_loss(anchors_, positives_, static_cast<float>(options_.temperature),
                        grad_anchors_, grad_positives_, &batch.weights, &accuracy);

  // KL on both windows of each pair, each pair weighted by w_b: mean over the 2n windows.
  weights2_.resize(2 * n);
  weights2_.head(n) = batch.weights;
  weights2_.tail(n) = batch.weights;
  nn::kl_to_standard_normal(mu_, log_std_, kl_);
  const double kl = static_cast<double>(weights2_.dot(kl_)) / static_cast<double>(2 * n);
  const double loss = nce + beta * kl;
  nn::check_finite(nce, "InfoNCE loss", kName, updates_);
  nn::check_finite(kl, "KL", kName, updates_);
  nn::check_finite(loss, "L_IB loss", kName, updates_);

  grad_unit_.resize(d, 2 * n);
  grad_unit_.leftCols(n) = grad_anchors_;
  grad_unit_.rightCols(n) = grad_positives_;
  nn::normalize_columns_backward(unit_, norms_, grad_unit_, grad_v_);
  grad_kl_ = (static_cast<float>(beta) / static_cast<float>(2 * n)) * weights2_;
  nn::kl_to_standard_normal_backward(mu_, log_std_, grad_kl_, grad_mu_, grad_log_std_);
  grad_mu_ += grad_v_;
  if (options_.contrast_sample)
    grad_log_std_.array() += grad_v_.array() * (z_ - mu_).array();  // dz/dlog_std = z - mu
  net_.backward(grad_mu_, grad_log_std_);
  opt_.step(&pool_);
  ++updates_;

  anchor_mu_ = mu_.leftCols(n);
  const nn::CentroidEstimate est = estimator_(anchor_mu_, batch.context_bins, batch.num_bins);
  metrics_[0].value = loss;
  metrics_[1].value = kl;
  metrics_[2].value = nce;
  metrics_[3].value = std::log(static_cast<double>(n)) - nce;
  metrics_[4].value = accuracy;
  metrics_[5].value = est.mi;
  metrics_[6].value = est.accuracy;
  // The centroid estimate, not the InfoNCE bound (mi_estimate in metrics): it is the one kl
  // reports too, so the sufficiency check and runs of both encoders compare.
  return {.loss = loss, .rate = kl, .mi_estimate = est.mi, .metrics = metrics_};
}

std::vector<nn::ParameterGroup> InfoNceEncoder::groups() const {
  auto& self = const_cast<InfoNceEncoder&>(*this);
  return {{"encoder", self.net_.mlp().parameters()}};
}

void InfoNceEncoder::save(std::ostream& out) const {
  nn::ArchiveWriter w;
  nn::write_encoder_sizes(w, kName, sizes());
  w.add_integer("infonce.updates", updates_);
  for (const auto& g : groups())
    nn::save_parameters(w, g.params, g.prefix);
  opt_.save(w, "infonce.adam");
  w.write(out);
}

void InfoNceEncoder::load(std::istream& in) {
  const nn::ArchiveReader r = nn::ArchiveReader::read(in, "infonce encoder state");
  std::string problems = nn::check_encoder_sizes(r, kName, sizes());
  problems += nn::check_update_count(r, kName);
  problems += opt_.check(r, "infonce.adam");
  if (!problems.empty()) {
    throw Error(r.source() +
                ": the saved infonce encoder does not match this configuration:" + problems);
  }
  nn::load_parameter_groups(r, groups(), "infonce encoder");
  opt_.load(r, "infonce.adam");
  updates_ = r.integer("infonce.updates");
}

}  // namespace bcpo::infonce
