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
#include "checkpoint_io.hpp"

namespace bcpo {

namespace fs = std::filesystem;

using namespace checkpoint_io;

namespace {

// 2: pending metrics rows and per-episode evaluation seeds (a format-1 checkpoint would fail
// halfway through resume, after some state was restored; the format check refuses it first).
constexpr std::int64_t kCheckpointFormat = 3;  // 3: the encoder's typed loss and rate

// The config text without the budget, which a resume may extend, the thread count, which
// changes no result, and the TensorBoard switch, which changes no result either (train's
// total_steps, threads and tensorboard: no other section has these keys).
std::vector<std::string> comparable_config(const std::string& yaml) {
  std::vector<std::string> lines;
  for (auto& line : split_lines(yaml)) {
    if (line.rfind("  total_steps:", 0) != 0 && line.rfind("  threads:", 0) != 0 &&
        line.rfind("  tensorboard:", 0) != 0)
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
  out.add_bytes("sampler", state_of(*run_.sampler));
  encoder_.save(out);
  metrics_.save(out);
  tensorboard_.save(out);
  buffer_.save(out, "replay");
  save_rng(out, "rng.env", env_rng_);
  save_rng(out, "rng.actions", action_rng_);
  save_rng(out, "rng.replay", replay_rng_);
  save_rng(out, "rng.updates", update_rng_);
  save_rng(out, "rng.contexts", context_rng_);
  out.add_integer("step", step_);
  out.add_integer("episodes", episodes_);
  out.add_integer("learning", learning_ ? 1 : 0);
  out.add_integer("updates", summary_.updates);
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i)
    out.add_number(std::string("phase_seconds.") + kTrainPhaseNames[i], summary_.phase_seconds[i]);
  out.add_integer("warmup_end_step", summary_.warmup_end_step);
  out.add_integer("next_checkpoint", next_checkpoint_);
  out.add_number("elapsed", elapsed_seconds());
  out.add_number("last_return", last_return_);
  out.add_bytes("metric_names", join_lines(metric_names_));
  std::vector<double> agent_metrics;
  for (const auto& [name, value] : last_metrics_)
    agent_metrics.push_back(value);
  out.add("agent_metrics", column(agent_metrics));
  out.add_bytes("warnings", join_lines(warnings_));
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
                  "'); only train.total_steps (and train.threads, train.tensorboard) may change "
                  "on resume");
    }
  }
  const std::int64_t step = in.integer("step");
  if (step > options_.total_steps) {
    throw Error(file.string() + ": the checkpoint is at step " + std::to_string(step) +
                ", past train.total_steps = " + std::to_string(options_.total_steps));
  }
  // Every part checks its own shapes before it changes anything of its own; the trainer's
  // fields are assigned only after all of them loaded.
  restore(*run_.agent, in.bytes("agent"), "agent", file);
  encoder_.load(in, file.string());
  restore(*run_.sampler, in.bytes("sampler"), "context sampler", file);
  ReplayBuffer buffer(obs_dim_, act_dim_, options_.buffer_capacity);
  buffer.load(in, "replay");
  metrics_.load(in);
  tensorboard_.load(in);

  buffer_ = std::move(buffer);
  load_rng(in, "rng.env", env_rng_);
  load_rng(in, "rng.actions", action_rng_);
  load_rng(in, "rng.replay", replay_rng_);
  load_rng(in, "rng.updates", update_rng_);
  load_rng(in, "rng.contexts", context_rng_);
  step_ = step;
  episodes_ = in.integer("episodes");
  learning_ = in.integer("learning") != 0;
  summary_.updates = in.integer("updates");
  summary_.encoder_updates = encoder_.updates();
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i) {
    // A checkpoint from before the phase timing starts them at zero.
    const std::string key = std::string("phase_seconds.") + kTrainPhaseNames[i];
    summary_.phase_seconds[i] = in.has(key) ? in.number(key) : 0.0;
  }
  summary_.warmup_end_step = in.integer("warmup_end_step");
  next_checkpoint_ = in.integer("next_checkpoint");
  elapsed_offset_ = in.number("elapsed");
  progress_.restart(elapsed_offset_, step_, summary_.updates);
  last_return_ = in.number("last_return");
  metric_names_ = split_lines(in.bytes("metric_names"));
  const std::vector<double> agent_metrics = read_column(in, "agent_metrics");
  last_metrics_.clear();
  for (std::size_t i = 0; i < agent_metrics.size() && i < metric_names_.size(); ++i)
    last_metrics_.emplace_back(metric_names_[i], agent_metrics[i]);
  warnings_ = split_lines(in.bytes("warnings"));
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
  episode_open_ = false;
  resumed_ = true;
  summary_.resumed_from_step = step_;
}

Trainer::KeptPolicy Trainer::current_policy(const EvalResult& result) const {
  return KeptPolicy{result.step, result.mean(), state_of(*run_.agent),
                    encoder_.encoder() ? state_of(*encoder_.encoder()) : std::string()};
}

void Trainer::load_policy(const KeptPolicy& policy, const std::string& what) {
  const fs::path where = dir_ / ("(" + what + ")");
  restore(*run_.agent, policy.agent, "agent", where);
  if (encoder_.encoder())
    restore(*encoder_.encoder(), policy.encoder, "encoder", where);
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
    warn(message);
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
