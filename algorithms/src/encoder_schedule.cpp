#include "bcpo/encoder_schedule.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/float_mode.hpp"
#include "bcpo/metrics_log.hpp"
#include "checkpoint_io.hpp"

namespace bcpo {

EncoderSchedule::EncoderSchedule(const TrainOptions& options, std::shared_ptr<Encoder> encoder,
                                 const ContextSpace& space, const ContextSampler& sampler,
                                 const ReplayBuffer& buffer, Setup setup)
    : options_(options),
      encoder_(std::move(encoder)),
      space_(space),
      sampler_(sampler),
      buffer_(buffer),
      setup_(std::move(setup)),
      encoder_rng_(Rng::derive(setup_.seed, "encoder")),
      latent_rng_(Rng::derive(setup_.seed, "latents")),
      bins_(space, options.mi_bins),
      fano_bound_(bins_.fano_bound(options.fano_delta)),
      cache_(setup_.observation_dim, setup_.action_dim, encoder_ ? encoder_->latent_dim() : 0) {
  if (encoder_) {
    latent_dim_ = encoder_->latent_dim();
    window_ = encoder_->window_length();
    trainable_ = encoder_->trainable();
  }
  if (options_.mi_heldout_every > 0) {
    heldout_offset_ = static_cast<std::int64_t>(
        Rng::derive(setup_.seed, "heldout-episodes")
            .below(static_cast<std::uint64_t>(options_.mi_heldout_every)));
  }
  if (setup_.auto_window && !setup_.rebuild)
    throw Error("encoder.auto_window needs the trainer to rebuild the encoder (no registry)");
}

double EncoderSchedule::beta_at(std::int64_t step) const {
  const std::int64_t span = options_.beta_anneal_steps > 0
                                ? options_.beta_anneal_steps
                                : std::max<std::int64_t>(options_.total_steps - learning_start_, 1);
  const double progress =
      std::clamp(static_cast<double>(step - learning_start_) / static_cast<double>(span), 0.0, 1.0);
  return options_.beta_start + (options_.beta_end - options_.beta_start) * progress;
}

void EncoderSchedule::begin_episode(std::int64_t id, const Context& context, bool sample_latent,
                                    ContextualPolicy& policy) {
  if (window_ > 0)
    cache_.add_episode(id);
  policy.begin(context, sample_latent, latent_rng_);
}

void EncoderSchedule::start_learning(std::int64_t step) {
  learning_start_ = step;
  if (trainable_ && options_.encoder_pretrain_steps > 0)
    pretrain(options_.encoder_pretrain_steps);
}

bool EncoderSchedule::after_episode(int length, std::int64_t step) {
  if (!trainable_ || options_.encoder_updates <= 0)
    return false;
  const int updates = updates_after_episode(length);
  // An episode too short for an update leaves the estimate as it was: nothing to check.
  if (updates <= 0)
    return false;
  update(updates, beta_at(step));
  const int window_before = window_;
  check_sufficiency(step);
  return window_ != window_before;
}

int EncoderSchedule::updates_after_episode(int length) {
  const std::int64_t period = options_.encoder_updates_per_steps;
  if (period == 0)
    return options_.encoder_updates;
  // The seed's episodes all last T steps, so N_enc per episode is N_enc per T steps; with early
  // termination (Hopper, Humanoid) short episodes would each get all N_enc. Integer credit keeps
  // the count exact over the run: floor(N_enc x (steps of the episodes so far) / T).
  update_credit_ += static_cast<std::int64_t>(options_.encoder_updates) * length;
  // In blocks, the updates wait until a whole N_enc is due: every inner loop makes the agent's
  // cached z stale, and re-encoding it after each short episode cost more than the updates.
  if (options_.encoder_update_blocks && update_credit_ < options_.encoder_updates * period)
    return 0;
  const std::int64_t updates = update_credit_ / period;
  update_credit_ -= updates * period;
  return static_cast<int>(updates);
}

void EncoderSchedule::pretrain(std::int64_t updates) {
  for (std::int64_t done = 0; done < updates;) {
    const int chunk = static_cast<int>(std::min<std::int64_t>(updates - done, 1000));
    update(chunk, options_.beta_start);
    done += chunk;
  }
}

void EncoderSchedule::update(int updates, double beta) {
  if (updates <= 0)
    return;
  const FlushDenormals flush(options_.flush_denormals);
  std::fill(metric_sums_.begin(), metric_sums_.end(), 0.0);
  double loss_sum = 0, rate_sum = 0, mi_sum = 0;
  collect_recent_episodes();
  for (int u = 0; u < updates; ++u) {
    build_batch();
    const EncoderUpdate result = encoder_->update(batch_, beta, encoder_rng_);
    if (!update_checked_)
      check_update(result);
    if (metric_names_.empty()) {
      for (const auto& m : result.metrics)
        metric_names_.emplace_back(m.name);
      metric_sums_.assign(result.metrics.size(), 0.0);
    }
    for (std::size_t i = 0; i < result.metrics.size() && i < metric_sums_.size(); ++i)
      metric_sums_[i] += result.metrics[i].value;
    loss_sum += result.loss;
    rate_sum += result.rate;
    mi_sum += result.mi_estimate;
  }
  metrics_.resize(metric_sums_.size());
  for (std::size_t i = 0; i < metric_sums_.size(); ++i)
    metrics_[i] = metric_sums_[i] / updates;
  // NaN (not reported) stays NaN.
  loss_ = loss_sum / updates;
  rate_ = rate_sum / updates;
  mi_estimate_ = mi_sum / updates;
  updates_ += updates;
  ++version_;  // every cached encoding is stale now
  beta_ = beta;
  if (options_.mi_heldout_every > 0)
    estimate_heldout();
}

void EncoderSchedule::estimate_heldout() {
  // O_k of the newest held-out episodes (as many as the inner loop has training episodes), encoded
  // with the encoder as it is now (means).
  std::vector<std::int64_t>& heldout_ids = heldout_ids_;
  heldout_ids.clear();
  for (std::size_t i = buffer_.episode_count(); i-- > 0 && heldout_ids.size() < recent_.size();) {
    const std::int64_t id = buffer_.episode_id(i);
    if (held_out(id) && buffer_.length_of(id) > setup_.window_start)
      heldout_ids.push_back(id);
  }
  const auto encode = [&](const std::vector<std::int64_t>& ids, Eigen::MatrixXf& means,
                          Eigen::VectorXi& bins) {
    const auto n = static_cast<Eigen::Index>(ids.size());
    const int obs_dim = setup_.observation_dim, act_dim = setup_.action_dim;
    estimate_windows_.steps.resize(static_cast<Eigen::Index>(window_) * (2 * obs_dim + act_dim), n);
    estimate_windows_.mask.resize(window_, n);
    estimate_contexts_.resize(static_cast<Eigen::Index>(space_.size()), n);
    bins.resize(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      const std::int64_t id = ids[static_cast<std::size_t>(j)];
      buffer_.fill_window(id, window_, window_, estimate_windows_, j, setup_.window_start);
      space_.normalize_into(buffer_.context_of(id), estimate_contexts_.col(j).data());
      bins[j] = bins_.of(buffer_.context_of(id));
    }
    if (n > 0)
      encoder_->encode(estimate_windows_, estimate_contexts_, means, estimate_log_std_);
  };
  // The classifier is fit on held-out windows too, in 5 folds (fit on four, scored on the
  // fifth), so that neither it nor its score rests on windows the encoder trained on (codes it
  // may have learned by heart).
  encode(heldout_ids, heldout_means_, heldout_bins_);
  const auto m = static_cast<Eigen::Index>(heldout_ids.size());
  constexpr Eigen::Index kFolds = 5;
  if (m < 2 * kFolds) {
    heldout_ = SufficiencyEstimate{std::numeric_limits<double>::quiet_NaN()};
    return;
  }
  // The bound pooled over the folds: H(C) of every held-out window less the mean of the folds'
  // cross-entropies (a fold's own H would be that of its few windows).
  SufficiencyEstimate total{0.0};
  total.accuracy = total.temperature = 0;
  Eigen::VectorXd counts = Eigen::VectorXd::Zero(bins_.count());
  for (Eigen::Index j = 0; j < m; ++j)
    counts[heldout_bins_[j]] += 1;
  for (Eigen::Index c = 0; c < counts.size(); ++c) {
    if (counts[c] > 0)
      total.entropy -=
          counts[c] / static_cast<double>(m) * std::log(counts[c] / static_cast<double>(m));
  }
  double cross_entropy = 0;
  for (Eigen::Index fold = 0; fold < kFolds; ++fold) {
    const Eigen::Index scored = (m - fold + kFolds - 1) / kFolds;  // columns fold, fold + 5, ...
    train_means_.resize(heldout_means_.rows(), m - scored);
    train_bins_.resize(m - scored);
    estimate_means_.resize(heldout_means_.rows(), scored);
    estimate_bins_.resize(scored);
    for (Eigen::Index j = 0, fit = 0, score = 0; j < m; ++j) {
      if (j % kFolds == fold) {
        estimate_means_.col(score) = heldout_means_.col(j);
        estimate_bins_[score++] = heldout_bins_[j];
      } else {
        train_means_.col(fit) = heldout_means_.col(j);
        train_bins_[fit++] = heldout_bins_[j];
      }
    }
    const SufficiencyEstimate e = heldout_estimator_(train_means_, train_bins_, estimate_means_,
                                                     estimate_bins_, bins_.count());
    const double share = static_cast<double>(scored) / static_cast<double>(m);
    cross_entropy += share * e.cross_entropy;
    total.accuracy += share * e.accuracy;
    total.temperature += share * e.temperature;
  }
  total.cross_entropy = cross_entropy;
  total.mi = std::clamp(total.entropy - cross_entropy, 0.0, total.entropy);
  heldout_ = total;
}

void EncoderSchedule::check_update(const EncoderUpdate& result) {
  update_checked_ = true;
  if (!std::isnan(result.mi_estimate))
    return;
  if (setup_.auto_window && !options_.sufficiency_heldout) {
    throw Error(fmt::format(
        "encoder '{}': encoder.auto_window grows the window while the I(C;Z) estimate stays "
        "under the Fano bound, but this encoder's update() reports no estimate "
        "(EncoderUpdate::mi_estimate is NaN): set auto_window: false, or report one "
        "(bcpo/encoder.hpp)",
        setup_.encoder_name));
  }
  // A resumed run checks again; the trainer records the warning once.
  if (setup_.warn) {
    setup_.warn(fmt::format(
        "warning: encoder '{}' reports no I(C;Z) estimate (EncoderUpdate::mi_estimate is NaN): "
        "the window-sufficiency check against the Fano bound is off for this run, and "
        "mi_estimate is null in summary.json",
        setup_.encoder_name));
  }
}

void EncoderSchedule::check_sufficiency(std::int64_t step) {
  const double estimate = checked_estimate();
  if (std::isnan(estimate))
    return;
  below_bound_ = estimate < fano_bound_ ? below_bound_ + 1 : 0;
  if (below_bound_ < options_.window_patience)
    return;
  const bool grow = setup_.auto_window && window_ < setup_.max_window;
  const std::string advice = grow                 ? ": doubling k"
                             : setup_.auto_window ? " (k is at encoder.max_window)"
                                                  : " (encoder.auto_window: true grows k)";
  if (!warned_window_) {
    if (setup_.warn) {
      setup_.warn(fmt::format(
          "warning: step {}: the {}I(C;Z) estimate ({:.3f} nats) stayed below the Fano bound "
          "({:.3f} nats: {} context bins, delta {}) for {} episodes with a window of k = {}; "
          "the window may not carry enough information about the context{}",
          step, options_.sufficiency_heldout ? "held-out " : "", estimate, fano_bound_,
          bins_.count(), options_.fano_delta, below_bound_, window_, advice));
    }
    warned_window_ = true;
  }
  if (grow)
    grow_window(step);
}

void EncoderSchedule::grow_window(std::int64_t step) {
  encoder_ = setup_.rebuild(std::min(2 * window_, setup_.max_window));
  window_ = encoder_->window_length();
  ++version_;
  below_bound_ = 0;
  warned_window_ = false;
  if (setup_.log)
    setup_.log(fmt::format("step {}: encoder rebuilt with a window of k = {}", step, window_));
  pretrain(options_.encoder_pretrain_steps);
}

void EncoderSchedule::collect_recent_episodes() {
  // The newest M episodes with at least one step (the one being collected included when the
  // warm-up ended inside it), with what every batch of this inner loop reads of them: the buffer
  // and the sampler do not change until the loop ends.
  recent_.clear();
  for (std::size_t i = buffer_.episode_count();
       i-- > 0 && static_cast<int>(recent_.size()) < options_.recent_episodes;) {
    const std::int64_t id = buffer_.episode_id(i);
    const int length = buffer_.length_of(id);
    if (length == 0 || held_out(id))
      continue;
    const Context& context = buffer_.context_of(id);
    const double then = buffer_.sampler_probability_of(id);
    const double w = then > 0 ? sampler_.probability(context) / then : 1.0;
    const double eps = options_.importance_clip;
    recent_.push_back(
        {id, length, bins_.of(context), static_cast<float>(std::clamp(w, 1.0 - eps, 1.0 + eps))});
  }
  if (recent_.empty()) {
    throw Error(options_.mi_heldout_every > 0
                    ? "trainer: no episode with a step to train the encoder on (one in " +
                          std::to_string(options_.mi_heldout_every) +
                          " is held out: train.mi_heldout_every)"
                    : "trainer: no episode with a step to train the encoder on");
  }
  recent_contexts_.resize(static_cast<Eigen::Index>(space_.size()),
                          static_cast<Eigen::Index>(recent_.size()));
  for (std::size_t j = 0; j < recent_.size(); ++j) {
    space_.normalize_into(buffer_.context_of(recent_[j].id),
                          recent_contexts_.col(static_cast<Eigen::Index>(j)).data());
  }
}

void EncoderSchedule::build_batch() {
  const int batch = options_.encoder_batch_size;
  const int k = window_, start = setup_.window_start;
  const int obs_dim = setup_.observation_dim, act_dim = setup_.action_dim;
  const Eigen::Index step_rows = static_cast<Eigen::Index>(k) * (2 * obs_dim + act_dim);
  EncoderBatch& e = batch_;
  e.windows.steps.resize(step_rows, batch);
  e.windows.mask.resize(k, batch);
  const bool positives = encoder_->needs_positives();
  if (positives) {
    e.positives.steps.resize(step_rows, batch);
    e.positives.mask.resize(k, batch);
  } else {
    e.positives.steps.resize(0, 0);
    e.positives.mask.resize(0, 0);
  }
  e.contexts.resize(static_cast<Eigen::Index>(space_.size()), batch);
  e.context_bins.resize(batch);
  e.num_bins = bins_.count();
  e.weights.resize(batch);
  e.observations.resize(obs_dim, batch);
  e.actions.resize(act_dim, batch);
  e.next_observations.resize(obs_dim, batch);
  for (int b = 0; b < batch; ++b) {
    const std::size_t pick = encoder_rng_.below(recent_.size());
    const RecentEpisode& episode = recent_[pick];
    const std::int64_t id = episode.id;
    const int length = episode.length;
    int steps = k;
    if (k > 1 && options_.partial_windows > 0 && encoder_rng_.uniform() < options_.partial_windows)
      steps = 1 + static_cast<int>(encoder_rng_.below(static_cast<std::uint64_t>(k - 1)));
    // A shifted window: more distinct windows per episode than O_k alone (the same dynamics).
    int window_first = start;
    if (options_.encoder_window_shift > 0) {
      window_first += static_cast<int>(
          encoder_rng_.below(static_cast<std::uint64_t>(options_.encoder_window_shift) + 1));
    }
    buffer_.fill_window(id, k, steps, e.windows, b, window_first);
    const int bin = episode.bin;
    if (positives) {
      if (length >= window_first + 2 * k) {
        // Another window of the same episode, after the sample's: the same dynamics.
        const int first = window_first + k +
                          static_cast<int>(encoder_rng_.below(
                              static_cast<std::uint64_t>(length - window_first - 2 * k + 1)));
        buffer_.fill_window(id, k, k, e.positives, b, first);
      } else {
        // A short episode: O_k of another recent episode of the same context bin, if any.
        std::int64_t other = id;
        for (int attempt = 0; attempt < 16; ++attempt) {
          const RecentEpisode& candidate = recent_[encoder_rng_.below(recent_.size())];
          if (candidate.id != id && candidate.bin == bin) {
            other = candidate.id;
            break;
          }
        }
        buffer_.fill_window(other, k, k, e.positives, b, start);
      }
    }
    e.contexts.col(b) = recent_contexts_.col(static_cast<Eigen::Index>(pick));
    e.context_bins[b] = bin;
    e.weights[b] = episode.weight;
    const int step = static_cast<int>(encoder_rng_.below(static_cast<std::uint64_t>(length)));
    buffer_.fill_transition(id, step, e.observations, e.actions, e.next_observations, b);
  }
}

void EncoderSchedule::fill_latents(ReplaySample& sample, const ReplayBuffer& buffer,
                                   bool sample_latent) {
  Eigen::MatrixXf& latents = sample.batch.latents;
  const auto batch = static_cast<Eigen::Index>(sample.episode_ids.size());
  if (latent_dim_ == 0) {
    latents.resize(0, batch);
    return;
  }
  if (window_ > 0) {
    cache_.fill(sample, buffer, *encoder_, window_, setup_.window_start, version_, space_,
                sample_latent, latent_rng_, latents);
    return;
  }
  // Window-free encoders (oracle) see the context, normalized over the train range; z is the
  // mean of q(z | c).
  context_matrix_.resize(static_cast<Eigen::Index>(space_.size()), batch);
  for (Eigen::Index b = 0; b < batch; ++b) {
    space_.normalize_into(buffer.context_of(sample.episode_ids[static_cast<std::size_t>(b)]),
                          context_matrix_.col(b).data());
  }
  no_windows_.steps.resize(0, batch);
  no_windows_.mask.resize(0, batch);
  encoder_->encode(no_windows_, context_matrix_, latents, latent_log_std_);
}

bool EncoderSchedule::expects_updates() const {
  return trainable_ && (options_.encoder_pretrain_steps > 0 || options_.encoder_updates > 0);
}

std::vector<std::string> EncoderSchedule::column_names() const {
  if (updates_ == 0)
    return {};
  std::vector<std::string> names{"beta", "window", "ib_loss", "ib_kl", "mi_estimate", "fano_bound"};
  if (options_.mi_heldout_every > 0)
    names.emplace_back("mi_heldout");
  for (const auto& name : metric_names_)
    names.push_back("encoder_" + name);
  return names;
}

std::vector<std::string> EncoderSchedule::row_cells() const {
  if (updates_ == 0)
    return {};
  std::vector<std::string> cells{format_metric(beta_),        std::to_string(window_),
                                 format_metric(loss_),        format_metric(rate_),
                                 format_metric(mi_estimate_), format_metric(fano_bound_)};
  if (options_.mi_heldout_every > 0)
    cells.push_back(format_metric(heldout_.mi));
  for (double v : metrics_)
    cells.push_back(format_metric(v));
  return cells;
}

void EncoderSchedule::save(nn::ArchiveWriter& out) const {
  using namespace checkpoint_io;
  if (encoder_)
    out.add_bytes("encoder", state_of(*encoder_));
  save_rng(out, "rng.encoder", encoder_rng_);
  save_rng(out, "rng.latents", latent_rng_);
  out.add_integer("learning_start", learning_start_);
  out.add_integer("encoder_updates", updates_);
  out.add_integer("encoder_version", version_);
  out.add_integer("encoder_update_credit", update_credit_);
  out.add_integer("window", window_);
  out.add_integer("below_bound", below_bound_);
  out.add_integer("warned_window", warned_window_ ? 1 : 0);
  out.add_number("beta", beta_);
  out.add_number("mi_estimate", mi_estimate_);
  out.add_number("encoder_loss", loss_);
  out.add_number("encoder_rate", rate_);
  if (options_.mi_heldout_every > 0)
    out.add_number("mi_heldout", heldout_.mi);
  out.add_bytes("encoder_metric_names", join_lines(metric_names_));
  out.add("encoder_metrics", column(metrics_));
  cache_.save(out);
}

void EncoderSchedule::load(const nn::ArchiveReader& in, const std::string& file) {
  using namespace checkpoint_io;
  if (encoder_) {
    if (!in.has("encoder"))
      throw Error(file + ": holds no encoder state, this run has an encoder");
    restore(*encoder_, in.bytes("encoder"), "encoder", file);
  }
  cache_.load(in);
  load_rng(in, "rng.encoder", encoder_rng_);
  load_rng(in, "rng.latents", latent_rng_);
  learning_start_ = in.integer("learning_start");
  updates_ = in.integer("encoder_updates");
  version_ = in.integer("encoder_version");
  // A checkpoint from before train.encoder_updates_per_steps ran N_enc per episode: no credit.
  update_credit_ = in.has("encoder_update_credit") ? in.integer("encoder_update_credit") : 0;
  below_bound_ = static_cast<int>(in.integer("below_bound"));
  warned_window_ = in.integer("warned_window") != 0;
  beta_ = in.number("beta");
  mi_estimate_ = in.number("mi_estimate");
  loss_ = in.number("encoder_loss");
  rate_ = in.number("encoder_rate");
  heldout_ = SufficiencyEstimate{in.has("mi_heldout") ? in.number("mi_heldout")
                                                      : std::numeric_limits<double>::quiet_NaN()};
  metric_names_ = split_lines(in.bytes("encoder_metric_names"));
  metrics_ = read_column(in, "encoder_metrics");
  metric_sums_.assign(metrics_.size(), 0.0);
}

}  // namespace bcpo
