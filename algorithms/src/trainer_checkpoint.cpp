// Checkpoints of the trainer: everything a run needs to continue exactly where it was, in one
// checksummed archive (bcpo/nn/serialize.hpp) written atomically. Taken at episode boundaries,
// so no environment state mid-episode is needed: each episode reseeds its env from a saved
// stream.
#include <algorithm>
#include <sstream>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/trainer.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

// 2: pending metrics rows and per-episode evaluation seeds (a format-1 checkpoint would fail
// halfway through resume, after some state was restored; the format check refuses it first).
constexpr std::int64_t kCheckpointFormat = 3;  // 3: the encoder's typed loss and rate

void save_rng(nn::ArchiveWriter& out, const std::string& name, const Rng& rng) {
  const Rng::State s = rng.state();
  for (std::size_t i = 0; i < s.words.size(); ++i)
    out.add_integer(name + ".w" + std::to_string(i), static_cast<std::int64_t>(s.words[i]));
  out.add_integer(name + ".has_normal", s.has_cached_normal ? 1 : 0);
  out.add_number(name + ".normal", s.cached_normal);
}

void load_rng(const nn::ArchiveReader& in, const std::string& name, Rng& rng) {
  Rng::State s;
  for (std::size_t i = 0; i < s.words.size(); ++i)
    s.words[i] = static_cast<std::uint64_t>(in.integer(name + ".w" + std::to_string(i)));
  s.has_cached_normal = in.integer(name + ".has_normal") != 0;
  s.cached_normal = in.number(name + ".normal");
  rng.set_state(s);
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items)
    out += item + '\n';
  return out;
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string line;
  while (std::getline(in, line))
    out.push_back(line);
  return out;
}

// Rows of metrics.csv still waiting for their header (a stop during the warm-up): cells joined by
// \x1f, the row's three parts by \x1e, rows by newlines.
template <class Row>
std::string pack_rows(const std::vector<Row>& rows) {
  std::string out;
  for (const Row& row : rows) {
    for (const auto* part : {&row.base, &row.agent, &row.encoder}) {
      for (std::size_t i = 0; i < part->size(); ++i)
        out += (i ? "\x1f" : "") + (*part)[i];
      out += '\x1e';
    }
    out += '\n';
  }
  return out;
}

std::vector<std::string> split_on(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::string item;
  for (char c : text) {
    if (c == separator) {
      out.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  if (!item.empty())
    out.push_back(item);
  return out;
}

nn::Matrix<double> column(const std::vector<double>& values) {
  nn::Matrix<double> m(static_cast<Eigen::Index>(values.size()), 1);
  for (std::size_t i = 0; i < values.size(); ++i)
    m(static_cast<Eigen::Index>(i), 0) = values[i];
  return m;
}

std::vector<double> read_column(const nn::ArchiveReader& in, const std::string& name) {
  const auto [rows, cols] = in.shape(name);
  nn::Matrix<double> m(rows, cols);
  in.get(name, m);
  return std::vector<double>(m.data(), m.data() + m.size());
}

template <class T>
std::string state_of(const T& component) {
  std::ostringstream out;
  component.save(out);
  return out.str();
}

template <class T>
void restore(T& component, const std::string& bytes, const std::string& what,
             const fs::path& file) {
  std::istringstream in(bytes);
  try {
    component.load(in);
  } catch (const std::exception& e) {
    throw Error(file.string() + ": the " + what + " state does not fit this run: " + e.what());
  }
}

// The config text without the budget, which a resume may extend, and the thread count, which
// changes no result (train.total_steps and train.threads: no other section has these keys).
std::vector<std::string> comparable_config(const std::string& yaml) {
  std::vector<std::string> lines;
  for (auto& line : split(yaml)) {
    if (line.rfind("  total_steps:", 0) != 0 && line.rfind("  threads:", 0) != 0)
      lines.push_back(line);
  }
  return lines;
}

}  // namespace

void Trainer::write_checkpoint() {
  nn::ArchiveWriter out;
  out.add_integer("format", kCheckpointFormat);
  out.add_bytes("config", to_yaml(config_));
  out.add_bytes("agent", state_of(*run_.agent));
  if (run_.encoder)
    out.add_bytes("encoder", state_of(*run_.encoder));
  out.add_bytes("sampler", state_of(*run_.sampler));
  buffer_.save(out, "replay");
  save_rng(out, "rng.env", env_rng_);
  save_rng(out, "rng.actions", action_rng_);
  save_rng(out, "rng.replay", replay_rng_);
  save_rng(out, "rng.updates", update_rng_);
  save_rng(out, "rng.contexts", context_rng_);
  save_rng(out, "rng.encoder", encoder_rng_);
  save_rng(out, "rng.latents", latent_rng_);
  out.add_integer("step", step_);
  out.add_integer("episodes", episodes_);
  out.add_integer("learning", learning_ ? 1 : 0);
  out.add_integer("learning_start", learning_start_);
  out.add_integer("updates", summary_.updates);
  out.add_integer("encoder_updates", summary_.encoder_updates);
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i)
    out.add_number(std::string("phase_seconds.") + kTrainPhaseNames[i], summary_.phase_seconds[i]);
  out.add_integer("warmup_end_step", summary_.warmup_end_step);
  out.add_integer("encoder_version", encoder_version_);
  out.add_integer("encoder_update_credit", encoder_update_credit_);
  out.add_integer("window", window_);
  out.add_integer("below_bound", below_bound_);
  out.add_integer("warned_window", warned_window_ ? 1 : 0);
  out.add_integer("next_checkpoint", next_checkpoint_);
  out.add_integer("header_written", header_written_ ? 1 : 0);
  out.add_integer("header_encoder_columns", static_cast<std::int64_t>(header_encoder_columns_));
  out.add_integer("last_row_step", last_row_step_);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  out.add_number("elapsed", elapsed);
  out.add_number("last_row_time", last_row_time_);
  out.add_number("last_return", last_return_);
  out.add_number("beta", beta_);
  out.add_number("mi_estimate", mi_estimate_);
  out.add_number("encoder_loss", encoder_loss_);
  out.add_number("encoder_rate", encoder_rate_);
  out.add_bytes("metric_names", join(metric_names_));
  std::vector<double> agent_metrics;
  for (const auto& [name, value] : last_metrics_)
    agent_metrics.push_back(value);
  out.add("agent_metrics", column(agent_metrics));
  out.add_bytes("encoder_metric_names", join(encoder_metric_names_));
  out.add("encoder_metrics", column(encoder_metrics_));
  out.add_bytes("warnings", join(warnings_));
  out.add_bytes("pending_rows", pack_rows(pending_rows_));
  std::vector<double> evaluations;  // step, then eval_episodes returns, per evaluation
  for (const auto& e : summary_.evaluations) {
    evaluations.push_back(static_cast<double>(e.step));
    evaluations.insert(evaluations.end(), e.returns.begin(), e.returns.end());
  }
  out.add("evaluations", column(evaluations));
  if (best_policy_.step >= 0) {
    out.add_integer("best.step", best_policy_.step);
    out.add_number("best.mean_return", best_policy_.mean_return);
    out.add_bytes("best.agent", best_policy_.agent);
    out.add_bytes("best.encoder", best_policy_.encoder);
  }
  // The cached encodings, so that a resumed run uses the very numbers the uninterrupted one does.
  out.add_integer("cache.first_id", cache_first_id_);
  std::vector<double> versions, steps;
  nn::Matrix<float> means(latent_dim_, static_cast<Eigen::Index>(cache_.size()));
  nn::Matrix<float> log_stds(latent_dim_, static_cast<Eigen::Index>(cache_.size()));
  means.setZero();
  log_stds.setZero();
  for (std::size_t i = 0; i < cache_.size(); ++i) {
    versions.push_back(static_cast<double>(cache_[i].version));
    steps.push_back(cache_[i].steps);
    if (cache_[i].mean.size() == latent_dim_) {
      means.col(static_cast<Eigen::Index>(i)) = cache_[i].mean;
      log_stds.col(static_cast<Eigen::Index>(i)) = cache_[i].log_std;
    }
  }
  out.add("cache.versions", column(versions));
  out.add("cache.steps", column(steps));
  out.add("cache.means", means);
  out.add("cache.log_stds", log_stds);
  std::error_code ec;
  const auto metrics_size = fs::file_size(dir_ / "metrics.csv", ec);
  out.add_integer("metrics_bytes", ec ? 0 : static_cast<std::int64_t>(metrics_size));
  out.write_file(checkpoint_path(dir_));
}

void Trainer::resume(const fs::path& file) {
  if (!fs::exists(file)) {
    throw Error(file.string() +
                ": no checkpoint (the run stopped before its first one; checkpoints are written "
                "every train.checkpoint_every steps after the warm-up, on SIGINT/SIGTERM and at "
                "the end)");
  }
  const nn::ArchiveReader in = nn::ArchiveReader::read_file(file);
  if (!in.has("format") || in.integer("format") != kCheckpointFormat)
    throw Error(file.string() + ": not a trainer checkpoint of this version (" +
                (in.has("format") ? "format " + std::to_string(in.integer("format"))
                                  : std::string("no format record")) +
                ", this bcpo reads format " + std::to_string(kCheckpointFormat) +
                "): start the run again");
  const std::string saved_text = in.bytes("config");
  const auto saved = comparable_config(saved_text);
  auto current = comparable_config(to_yaml(config_));
  // A checkpoint from before a train key existed matches this run where the run holds the key
  // at the value the checkpoint was trained with (bcpo train --resume sets it), and only there.
  for (const LaterTrainKey& later : later_train_keys()) {
    if (!resolved_config_has_train_key(saved_text, later.key))
      std::erase(current, fmt::format("  {}: {}", later.key, later.value_before));
  }
  for (std::size_t i = 0; i < std::max(saved.size(), current.size()); ++i) {
    const std::string a = i < saved.size() ? saved[i] : "<end>";
    const std::string b = i < current.size() ? current[i] : "<end>";
    if (a != b) {
      throw Error(file.string() + ": written by another config (line " + std::to_string(i + 1) +
                  " of the resolved config: checkpoint '" + a + "', this run '" + b +
                  "'); only train.total_steps (and train.threads) may change on resume");
    }
  }
  const std::int64_t step = in.integer("step");
  if (step > options_.total_steps) {
    throw Error(file.string() + ": the checkpoint is at step " + std::to_string(step) +
                ", past train.total_steps = " + std::to_string(options_.total_steps));
  }
  // Every component checks its own shapes before changing anything; the trainer's fields are
  // assigned only after all of them loaded.
  restore(*run_.agent, in.bytes("agent"), "agent", file);
  if (run_.encoder) {
    if (!in.has("encoder"))
      throw Error(file.string() + ": holds no encoder state, this run has an encoder");
    restore(*run_.encoder, in.bytes("encoder"), "encoder", file);
  }
  restore(*run_.sampler, in.bytes("sampler"), "context sampler", file);
  ReplayBuffer buffer(obs_dim_, act_dim_, options_.buffer_capacity);
  buffer.load(in, "replay");
  const std::vector<double> versions = read_column(in, "cache.versions");
  const std::vector<double> steps = read_column(in, "cache.steps");
  nn::Matrix<float> means(latent_dim_, static_cast<Eigen::Index>(versions.size()));
  nn::Matrix<float> log_stds(latent_dim_, static_cast<Eigen::Index>(versions.size()));
  in.get("cache.means", means);
  in.get("cache.log_stds", log_stds);

  buffer_ = std::move(buffer);
  load_rng(in, "rng.env", env_rng_);
  load_rng(in, "rng.actions", action_rng_);
  load_rng(in, "rng.replay", replay_rng_);
  load_rng(in, "rng.updates", update_rng_);
  load_rng(in, "rng.contexts", context_rng_);
  load_rng(in, "rng.encoder", encoder_rng_);
  load_rng(in, "rng.latents", latent_rng_);
  step_ = step;
  episodes_ = in.integer("episodes");
  learning_ = in.integer("learning") != 0;
  learning_start_ = in.integer("learning_start");
  summary_.updates = in.integer("updates");
  summary_.encoder_updates = in.integer("encoder_updates");
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i) {
    // A checkpoint from before the phase timing starts them at zero.
    const std::string key = std::string("phase_seconds.") + kTrainPhaseNames[i];
    summary_.phase_seconds[i] = in.has(key) ? in.number(key) : 0.0;
  }
  summary_.warmup_end_step = in.integer("warmup_end_step");
  encoder_version_ = in.integer("encoder_version");
  // A checkpoint from before train.encoder_updates_per_steps ran N_enc per episode: no credit.
  encoder_update_credit_ =
      in.has("encoder_update_credit") ? in.integer("encoder_update_credit") : 0;
  below_bound_ = static_cast<int>(in.integer("below_bound"));
  warned_window_ = in.integer("warned_window") != 0;
  next_checkpoint_ = in.integer("next_checkpoint");
  header_written_ = in.integer("header_written") != 0;
  header_encoder_columns_ = static_cast<std::size_t>(in.integer("header_encoder_columns"));
  last_row_step_ = in.integer("last_row_step");
  elapsed_offset_ = in.number("elapsed");
  last_row_time_ = in.number("last_row_time");
  last_log_time_ = elapsed_offset_;
  progress_step_ = step_;
  progress_updates_ = summary_.updates;
  last_return_ = in.number("last_return");
  beta_ = in.number("beta");
  mi_estimate_ = in.number("mi_estimate");
  encoder_loss_ = in.number("encoder_loss");
  encoder_rate_ = in.number("encoder_rate");
  metric_names_ = split(in.bytes("metric_names"));
  const std::vector<double> agent_metrics = read_column(in, "agent_metrics");
  last_metrics_.clear();
  for (std::size_t i = 0; i < agent_metrics.size() && i < metric_names_.size(); ++i)
    last_metrics_.emplace_back(metric_names_[i], agent_metrics[i]);
  encoder_metric_names_ = split(in.bytes("encoder_metric_names"));
  encoder_metrics_ = read_column(in, "encoder_metrics");
  encoder_metric_sums_.assign(encoder_metrics_.size(), 0.0);
  warnings_ = split(in.bytes("warnings"));
  pending_rows_.clear();
  for (const std::string& line : split(in.bytes("pending_rows"))) {
    const std::vector<std::string> parts = split_on(line, '\x1e');
    MetricsRow row;
    std::vector<std::string>* targets[] = {&row.base, &row.agent, &row.encoder};
    for (std::size_t p = 0; p < parts.size() && p < 3; ++p)
      *targets[p] = split_on(parts[p], '\x1f');
    pending_rows_.push_back(std::move(row));
  }
  const std::vector<double> evaluations = read_column(in, "evaluations");
  summary_.evaluations.clear();
  const std::size_t per = 1 + static_cast<std::size_t>(options_.eval_episodes);
  for (std::size_t i = 0; i + per <= evaluations.size(); i += per) {
    EvalResult e;
    e.step = static_cast<std::int64_t>(evaluations[i]);
    e.returns.assign(evaluations.begin() + static_cast<std::ptrdiff_t>(i + 1),
                     evaluations.begin() + static_cast<std::ptrdiff_t>(i + per));
    summary_.evaluations.push_back(std::move(e));
  }
  best_policy_ = KeptPolicy{};
  if (in.has("best.step")) {
    best_policy_.step = in.integer("best.step");
    best_policy_.mean_return = in.number("best.mean_return");
    best_policy_.agent = in.bytes("best.agent");
    best_policy_.encoder = in.bytes("best.encoder");
  }
  cache_first_id_ = in.integer("cache.first_id");
  cache_.clear();
  for (std::size_t i = 0; i < versions.size(); ++i) {
    CachedLatent entry;
    entry.version = static_cast<std::int64_t>(versions[i]);
    entry.steps = static_cast<int>(steps[i]);
    if (entry.version >= 0) {
      entry.mean = means.col(static_cast<Eigen::Index>(i));
      entry.log_std = log_stds.col(static_cast<Eigen::Index>(i));
    }
    cache_.push_back(std::move(entry));
  }
  metrics_bytes_ = static_cast<std::uintmax_t>(in.integer("metrics_bytes"));
  episode_open_ = false;
  resumed_ = true;
  summary_.resumed_from_step = step_;
}

Trainer::KeptPolicy Trainer::current_policy(const EvalResult& result) const {
  return KeptPolicy{result.step, result.mean(), state_of(*run_.agent),
                    run_.encoder ? state_of(*run_.encoder) : std::string()};
}

void Trainer::load_policy(const KeptPolicy& policy, const std::string& what) {
  const fs::path where = dir_ / ("(" + what + ")");
  restore(*run_.agent, policy.agent, "agent", where);
  if (run_.encoder)
    restore(*run_.encoder, policy.encoder, "encoder", where);
}

void Trainer::consider_for_final_policy(const EvalResult& result) {
  // NaN never matches; ties go to the later policy, trained longer on the same return.
  if (options_.keep_best_policy &&
      (best_policy_.step < 0 || result.mean() >= best_policy_.mean_return))
    best_policy_ = current_policy(result);
}

std::optional<Trainer::KeptPolicy> Trainer::settle_final_policy() {
  const EvalResult& last = summary_.evaluations.back();
  consider_for_final_policy(last);
  summary_.final_evaluation = last;
  if (!options_.keep_best_policy || best_policy_.step == last.step)
    return std::nullopt;
  KeptPolicy last_policy = current_policy(last);
  load_policy(best_policy_, fmt::format("the kept policy of step {}", best_policy_.step));
  // Evaluated again rather than copied: the same contexts and resets give the same return
  // unless the plugins' load() left out state that act() or encode() reads.
  summary_.final_evaluation = evaluate();
  summary_.final_evaluation.step = best_policy_.step;
  if (summary_.final_evaluation.mean() != best_policy_.mean_return) {
    const std::string message = fmt::format(
        "warning: the kept policy of step {} scored {} when evaluated there and {} after "
        "load(): the agent's or the encoder's save()/load() does not restore everything its "
        "policy reads (docs/plugins.md)",
        best_policy_.step, best_policy_.mean_return, summary_.final_evaluation.mean());
    warnings_.push_back(message);
    if (log_)
      log_(message);
  }
  if (log_) {
    log_(
        fmt::format("final policy: the one of step {} (evaluation return {:.1f}; the last "
                    "policy's {:.1f})",
                    best_policy_.step, summary_.final_evaluation.mean(), last.mean()));
  }
  return last_policy;
}

}  // namespace bcpo
