#include "kl.hpp"

#include <cmath>
#include <istream>
#include <ostream>

#include "bcpo/error.hpp"
#include "bcpo/nn/distributions.hpp"
#include "bcpo/nn/losses.hpp"
#include "next_state_delta.hpp"

namespace bcpo::kl {

namespace {
constexpr const char* kName = "kl";
// Soft bounds of the decoder's log std.
constexpr float kDecoderLogStdMin = -7.0f;
constexpr float kDecoderLogStdMax = 2.0f;

int target_dim_of(DecoderTarget t, int obs_dim, int context_dim) {
  return t == DecoderTarget::context ? context_dim : obs_dim;
}
int decoder_input_dim(DecoderTarget t, int obs_dim, int act_dim, int latent) {
  return t == DecoderTarget::context ? latent : obs_dim + act_dim + latent;
}
nn::MlpSpec sized(nn::MlpSpec spec, Eigen::Index in, Eigen::Index out) {
  spec.input_dim = in;
  spec.output_dim = out;
  return spec;
}
int checked_context_dim(DecoderTarget t, const EncoderArgs& args) {
  const int c = static_cast<int>(args.context_space.size());
  if (t == DecoderTarget::context && c < 1) {
    throw Error(
        "kl: decoder_target 'context' needs an environment with context features (this one has "
        "none); use decoder_target: next_state");
  }
  return c;
}
}  // namespace

ConfigSchema config_schema() {
  ConfigSchema s;
  nn::declare_window_encoder_keys(s);
  s.string("decoder_target", "context",
           "what the decoder predicts from z: the normalized context label, or the next state "
           "from (s, a, z)")
      .one_of({"context", "next_state"});
  nn::declare_mlp_keys(s, "decoder_", {256, 256}, nn::Norm::none, nn::Activation::relu, "decoder");
  s.boolean("normalize_windows", false,
            "standardize every feature (s, a, s') at every position of a window by the running "
            "mean and variance of that position over the windows trained on, before the network "
            "(raw observations mix scales; the context's effect on a window can be small beside "
            "them and beside the differences between positions)");
  s.string("window_next_state", "absolute",
           "what each step of a window gives the network for s': the next observation itself "
           "(absolute) or its change s' - s (delta), which leaves out the state every step "
           "repeats")
      .one_of({"absolute", "delta"});
  return s;
}

KlOptions options_from_config(const ConfigSection& c) {
  KlOptions o;
  o.encoder = nn::window_encoder_options(c);
  o.target = c.string("decoder_target") == "next_state" ? DecoderTarget::next_state
                                                        : DecoderTarget::context;
  o.decoder = nn::MlpSpec::from_config(c, "decoder_", 1, 1);
  o.normalize_windows = c.boolean("normalize_windows");
  o.next_state_delta = c.string("window_next_state") == "delta";
  return o;
}

KlEncoder::KlEncoder(const KlOptions& o, const EncoderArgs& args)
    : options_(o),
      obs_dim_(args.observation_dim),
      act_dim_(args.action_dim),
      context_dim_(checked_context_dim(o.target, args)),
      target_dim_(target_dim_of(o.target, args.observation_dim, context_dim_)),
      net_([&]() -> nn::WindowNetwork {
        Rng rng = Rng::derive(args.seed, "kl-encoder");
        return nn::WindowNetwork(o.encoder, args.observation_dim, args.action_dim, rng, kName);
      }()),
      decoder_([&] {
        Rng rng = Rng::derive(args.seed, "kl-decoder");
        return nn::Mlp<float>(
            sized(o.decoder, decoder_input_dim(o.target, obs_dim_, act_dim_, o.encoder.latent_dim),
                  2 * target_dim_),
            rng, "decoder");
      }()),
      opt_(
          [&] {
            auto p = net_.mlp().parameters();
            for (auto* x : decoder_.parameters())
              p.push_back(x);
            return p;
          }(),
          {.lr = o.encoder.lr, .max_grad_norm = o.encoder.max_grad_norm}),
      pool_(args.threads),
      standardizer_(2 * static_cast<Eigen::Index>(args.observation_dim) + args.action_dim,
                    o.encoder.window) {
  net_.mlp().set_pool(&pool_);
  decoder_.set_pool(&pool_);
  metrics_ = {{"loss", 0}, {"kl", 0}, {"nll", 0}, {"mi_estimate", 0}, {"context_accuracy", 0}};
}

void KlEncoder::encode(const WindowBatch& windows, const Eigen::MatrixXf& /*contexts*/,
                       Eigen::MatrixXf& mean, Eigen::MatrixXf& log_std) {
  net_.check(windows, "encode() windows");
  net_.infer(prepared(windows, false), mean, log_std);
}

const WindowBatch& KlEncoder::prepared(const WindowBatch& windows, bool observe) {
  const WindowBatch* w = &windows;
  if (options_.next_state_delta) {
    next_state_deltas(*w, deltas_, obs_dim_, act_dim_);
    w = &deltas_;
  }
  if (options_.normalize_windows) {
    if (observe)
      standardizer_.observe(*w);
    standardizer_.apply(*w, standardized_);
    w = &standardized_;
  }
  return *w;
}

void KlEncoder::check_batch(const EncoderBatch& b) const {
  nn::check_encoder_batch_common(b, kName);
  const Eigen::Index n = b.size();
  net_.check(b.windows, "update() windows", n);
  if (options_.target == DecoderTarget::context) {
    if (b.contexts.rows() != context_dim_ || b.contexts.cols() != n) {
      throw Error("kl: update() contexts are " + std::to_string(b.contexts.rows()) + "x" +
                  std::to_string(b.contexts.cols()) + ", expected " + std::to_string(context_dim_) +
                  "x" + std::to_string(n));
    }
  } else if (b.observations.rows() != obs_dim_ || b.observations.cols() != n ||
             b.actions.rows() != act_dim_ || b.actions.cols() != n ||
             b.next_observations.rows() != obs_dim_ || b.next_observations.cols() != n) {
    throw Error(
        "kl: update() transitions have the wrong shapes (observations " +
        std::to_string(b.observations.rows()) + "x" + std::to_string(b.observations.cols()) +
        ", actions " + std::to_string(b.actions.rows()) + "x" + std::to_string(b.actions.cols()) +
        ", next observations " + std::to_string(b.next_observations.rows()) + "x" +
        std::to_string(b.next_observations.cols()) + "; expected " + std::to_string(obs_dim_) +
        "/" + std::to_string(act_dim_) + " rows and " + std::to_string(n) + " columns)");
  }
}

EncoderUpdate KlEncoder::update(const EncoderBatch& batch, double beta, Rng& rng) {
  check_batch(batch);
  if (!(std::isfinite(beta) && beta >= 0))
    throw Error("kl: update() beta must be finite and >= 0, got " + std::to_string(beta));
  const Eigen::Index n = batch.size();
  const int d = net_.latent_dim();
  const float inv_n = 1.0f / static_cast<float>(n);
  opt_.zero_grad();
  opt_.prefetch_values(&pool_);  // the forward pass reads them on both threads

  // q(z | O_k) and a reparameterized sample.
  input_.resize(net_.input_rows(), n);
  net_.fill_input(prepared(batch.windows, true), input_, 0);
  net_.forward(input_, mu_, log_std_);
  nn::standard_normal(rng, d, n, eps_);
  nn::gaussian_rsample(mu_, log_std_, eps_, z_);

  // Decoder p(target | z) (or p(s' | s, a, z), its mean residual on s).
  if (options_.target == DecoderTarget::context) {
    dec_in_ = z_;
    target_ = batch.contexts;
  } else {
    dec_in_.resize(obs_dim_ + act_dim_ + d, n);
    dec_in_.topRows(obs_dim_) = batch.observations;
    dec_in_.middleRows(obs_dim_, act_dim_) = batch.actions;
    dec_in_.bottomRows(d) = z_;
    target_ = batch.next_observations;
  }
  const MatrixF& head = decoder_.forward(dec_in_);
  const int t = target_dim_;
  dec_mean_ = head.topRows(t);
  if (options_.target == DecoderTarget::next_state)
    dec_mean_ += batch.observations;
  dec_log_std_.resize(t, n);
  dec_log_std_.array() = kDecoderLogStdMin + 0.5f * (kDecoderLogStdMax - kDecoderLogStdMin) *
                                                 (head.bottomRows(t).array().tanh() + 1.0f);
  const double nll = nn::gaussian_nll_loss(dec_mean_, dec_log_std_, target_, grad_dec_mean_,
                                           grad_dec_log_std_, &batch.weights);

  // KL(q || N(0, I)), weighted mean.
  nn::kl_to_standard_normal(mu_, log_std_, kl_);
  const double kl = static_cast<double>(batch.weights.dot(kl_)) / static_cast<double>(n);
  const double loss = beta * kl + nll;
  nn::check_finite(nll, "decoder NLL", kName, updates_);
  nn::check_finite(kl, "KL", kName, updates_);
  nn::check_finite(loss, "L_IB loss", kName, updates_);

  // Backward: decoder, then z -> (mu, log_std), plus the KL term.
  grad_dec_head_.resize(2 * t, n);
  grad_dec_head_.topRows(t) = grad_dec_mean_;
  grad_dec_head_.bottomRows(t).array() = grad_dec_log_std_.array() * 0.5f *
                                         (kDecoderLogStdMax - kDecoderLogStdMin) *
                                         (1.0f - head.bottomRows(t).array().tanh().square());
  const MatrixF& grad_in = decoder_.backward(grad_dec_head_, {.need_input_grad = true});
  grad_z_ = grad_in.bottomRows(d);
  grad_kl_ = (static_cast<float>(beta) * inv_n) * batch.weights;
  nn::kl_to_standard_normal_backward(mu_, log_std_, grad_kl_, grad_mu_, grad_log_std_);
  grad_mu_ += grad_z_;
  // z = mu + exp(log_std) eps: dz/dlog_std = exp(log_std) eps = z - mu.
  grad_log_std_.array() += grad_z_.array() * (z_ - mu_).array();
  net_.backward(grad_mu_, grad_log_std_);
  opt_.step(&pool_);
  ++updates_;

  const nn::CentroidEstimate est = estimator_(mu_, batch.context_bins, batch.num_bins);
  metrics_[0].value = loss;
  metrics_[1].value = kl;
  metrics_[2].value = nll;
  metrics_[3].value = est.mi;
  metrics_[4].value = est.accuracy;
  return {.loss = loss, .rate = kl, .mi_estimate = est.mi, .metrics = metrics_};
}

std::vector<nn::ParameterGroup> KlEncoder::groups() const {
  auto& self = const_cast<KlEncoder&>(*this);
  return {{"encoder", self.net_.mlp().parameters()}, {"decoder", self.decoder_.parameters()}};
}

void KlEncoder::save(std::ostream& out) const {
  nn::ArchiveWriter w;
  nn::write_encoder_sizes(w, kName, sizes());
  w.add_integer("kl.decoder_target", static_cast<std::int64_t>(options_.target));
  w.add_integer("kl.target_dim", target_dim_);
  w.add_integer("kl.updates", updates_);
  if (options_.next_state_delta)
    w.add_integer("kl.window_next_state_delta", 1);
  for (const auto& g : groups())
    nn::save_parameters(w, g.params, g.prefix);
  opt_.save(w, "kl.adam");
  if (options_.normalize_windows)
    standardizer_.save(w, "kl.windows");
  w.write(out);
}

void KlEncoder::load(std::istream& in) {
  const nn::ArchiveReader r = nn::ArchiveReader::read(in, "kl encoder state");
  // Everything is checked before anything changes.
  std::string problems = nn::check_encoder_sizes(r, kName, sizes());
  problems +=
      nn::check_integer_record(r, "kl.decoder_target", static_cast<std::int64_t>(options_.target));
  problems += nn::check_integer_record(r, "kl.target_dim", target_dim_);
  problems += nn::check_update_count(r, kName);
  problems += opt_.check(r, "kl.adam");
  if (options_.normalize_windows)
    problems += standardizer_.check(r, "kl.windows");
  else if (r.has("kl.windows.counts") || r.has("kl.windows.count"))
    problems +=
        "\n  kl.windows: saved with encoder.normalize_windows: true, which this config "
        "leaves false";
  if (options_.next_state_delta != r.has("kl.window_next_state_delta")) {
    problems += std::string("\n  kl.window_next_state: saved as ") +
                (options_.next_state_delta ? "absolute" : "delta") + ", configured as " +
                (options_.next_state_delta ? "delta" : "absolute");
  }
  if (!problems.empty()) {
    throw Error(r.source() +
                ": the saved kl encoder does not match this configuration:" + problems);
  }
  nn::load_parameter_groups(r, groups(), "kl encoder");
  opt_.load(r, "kl.adam");
  if (options_.normalize_windows)
    standardizer_.load(r, "kl.windows");
  updates_ = r.integer("kl.updates");
}

}  // namespace bcpo::kl
