#include "bcpo/trainer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <numeric>
#include <sstream>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/float_mode.hpp"
#include "bcpo/io.hpp"
#include "bcpo/run_model.hpp"

namespace bcpo {

namespace fs = std::filesystem;

double EvalResult::mean() const {
  if (returns.empty())
    return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(returns.begin(), returns.end(), 0.0) / static_cast<double>(returns.size());
}

namespace {

std::string encoder_name(const ConfigNode& config) {
  const ConfigNode* section = config.find("encoder");
  const ConfigNode* name = section ? section->find("name") : nullptr;
  return name ? name->text() : std::string();
}

}  // namespace

Trainer::Trainer(ConfigNode resolved, RunComponents run, fs::path run_dir,
                 std::function<void(const std::string&)> log, const Registry* registry) try
    // Plugin folders absolute: the run folder's config.yaml and checkpoint are read back from
    // the run folder (resume), where relative entries would point elsewhere.
    : config_(with_absolute_plugin_path(resolved)),
      run_(std::move(run)),
      dir_(std::move(run_dir)),
      log_(std::move(log)),
      registry_(registry),
      options_(validate_run(config_, run_)),  // before the replay buffer is allocated
      seed_(static_cast<std::uint64_t>(*parse_integer(*config_.find("seed")))),
      buffer_(static_cast<int>(run_.env->info().observation_space.dim()),
              static_cast<int>(run_.env->info().action_space.dim()), options_.buffer_capacity),
      // One stream per purpose: a change in one component's draws leaves the others' alone.
      env_rng_(Rng::derive(seed_, "env")),
      action_rng_(Rng::derive(seed_, "actions")),
      replay_rng_(Rng::derive(seed_, "replay")),
      update_rng_(Rng::derive(seed_, "updates")),
      context_rng_(Rng::derive(seed_, "contexts")),
      obs_dim_(static_cast<int>(run_.env->info().observation_space.dim())),
      act_dim_(static_cast<int>(run_.env->info().action_space.dim())),
      encoder_(
          options_, std::move(run_.encoder), run_.context_space, *run_.sampler, buffer_,
          EncoderSchedule::Setup{obs_dim_, act_dim_, seed_, encoder_name(config_),
                                 window_keys(config_).auto_window, window_keys(config_).max_window,
                                 run_.window.start,
                                 registry_ ? EncoderSchedule::RebuildEncoder([this](int window) {
                                   return rebuild_encoder(window);
                                 })
                                           : EncoderSchedule::RebuildEncoder(),
                                 log_, [this](const std::string& message) { warn(message); }}),
      eval_seed_(Rng::derive(seed_, "eval-env").next_u64()),
      metrics_(dir_ / "metrics.csv"),
      tensorboard_(dir_, options_.tensorboard, options_.log_every_seconds,
                   [this](const std::string& message) { warn(message); }),
      progress_(log_, options_.log_every_seconds) {
  if (!run_.agent) {
    throw ConfigError(config_.location().str() +
                      ": the config has no 'agent' section; training "
                      "needs one (e.g. agent: {name: sac})");
  }
  metrics_.set_row_listener([this](const MetricsHeader& header, const MetricsRow& row) {
    tensorboard_.add_row(header, row);
  });
  Rng eval_contexts = Rng::derive(seed_, "eval-contexts");
  for (int i = 0; i < options_.eval_episodes; ++i)
    eval_contexts_.push_back(sample_context(eval_contexts));
  action_.resize(act_dim_);
  make_policies();
  sample_.batch.latents.resize(encoder_.latent_dim(), options_.batch_size);
} catch (const std::bad_alloc&) {
  throw Error(
      "out of memory while setting up the run: its sizes come from train.buffer_capacity, "
      "train.eval_episodes, train.batch_size and the plugins' network sizes; lower them");
}

void Trainer::make_policies() {
  policy_ = std::make_unique<ContextualPolicy>(run_.agent.get(), encoder_.encoder(),
                                               run_.context_space, obs_dim_, act_dim_, run_.window);
  eval_policy_ = std::make_unique<ContextualPolicy>(
      run_.agent.get(), encoder_.encoder(), run_.context_space, obs_dim_, act_dim_, run_.window);
}

void Trainer::warn(const std::string& message) {
  // A resumed run may meet a warning of its first part again: it is recorded once.
  if (std::find(warnings_.begin(), warnings_.end(), message) != warnings_.end())
    return;
  warnings_.push_back(message);
  if (log_)
    log_(message);
}

void Trainer::enter_phase(Phase next) {
  static_assert(kTrainPhaseNames.size() == static_cast<std::size_t>(Phase::saving) + 1,
                "a name in summary.json for every phase");
  const auto now = std::chrono::steady_clock::now();
  summary_.phase_seconds[static_cast<std::size_t>(phase_)] +=
      std::chrono::duration<double>(now - phase_start_).count();
  phase_start_ = now;
  phase_ = next;
}

double Trainer::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

bool Trainer::in_warmup() const {
  return step_ < options_.warmup_steps || episodes_ < options_.warmup_episodes;
}

Context Trainer::sample_context(Rng& rng, double* density_out) {
  Context context = run_.sampler->sample(rng);
  const auto breach = [&](const std::string& what) -> Error {
    const RunPlugin* sampler = run_.plugin(PluginKind::context_sampler);
    return Error(fmt::format("context sampler '{}': {} (its contract: bcpo/context_sampler.hpp)",
                             sampler != nullptr ? sampler->name : std::string("?"), what));
  };
  try {
    run_.context_space.validate(context);
  } catch (const ContextError& e) {
    throw breach(std::string("sample() returned an invalid context: ") + e.what());
  }
  if (!in_train_range(run_.context_space, context)) {
    throw breach("sample() returned " + run_.context_space.format(context) +
                 ", outside the train ranges");
  }
  const double density = run_.sampler->probability(context);
  if (!std::isfinite(density) || density < 0) {
    throw breach(fmt::format("probability() of its own sample {} is {}, not a finite density",
                             run_.context_space.format(context), density));
  }
  if (density_out != nullptr)
    *density_out = density;
  return context;
}

void Trainer::start_episode() {
  double density = 0;
  context_ = sample_context(context_rng_, &density);
  run_.env->set_context(context_);
  // A seed per episode from the saved stream: a resumed run resets as the uninterrupted one.
  run_.env->seed(env_rng_.next_u64());
  run_.env->reset(observation_);
  episode_open_ = true;
  const std::int64_t id = buffer_.begin_episode(context_, density);
  encoder_.begin_episode(id, context_, options_.sample_latent, *policy_);
  episode_return_ = 0;
  episode_length_ = 0;
}

void Trainer::collect_step() {
  const BoxSpace& space = run_.env->info().action_space;
  // The warm-up's actions are random, except where the window's probe plays its own.
  if (!learning_ && !policy_->probing()) {
    for (std::size_t i = 0; i < action_.size(); ++i) {
      action_[i] = static_cast<float>(action_rng_.uniform(space.low[i], space.high[i]));
    }
  } else {
    policy_->act({observation_.data(), static_cast<std::size_t>(observation_.size())}, false,
                 action_rng_, action_);
  }
  run_.env->step(action_, result_);
  const std::span<const float> obs(observation_.data(), static_cast<std::size_t>(obs_dim_));
  const std::span<const float> next(result_.observation.data(),
                                    static_cast<std::size_t>(result_.observation.size()));
  buffer_.add(obs, action_, result_.reward, next, result_.terminated);
  policy_->record(obs, action_, next);
  episode_return_ += result_.reward;
  ++episode_length_;
  observation_ = result_.observation;
  ++step_;
}

void Trainer::end_warmup() {
  learning_ = true;
  summary_.warmup_end_step = step_;
  if (encoder_.trainable()) {
    enter_phase(Phase::encoder_update);
    encoder_.start_learning(step_);
    enter_phase(Phase::collecting);
  } else {
    encoder_.start_learning(step_);
  }
  if (encoder_.trainable() && options_.encoder_pretrain_steps > 0 && log_) {
    log_(
        fmt::format("step {}: warm-up over ({} episodes); encoder pretrained for {} updates, "
                    "I(C;Z) estimate {:.3f} nats (Fano bound {:.3f}, {} bins)",
                    step_, episodes_, options_.encoder_pretrain_steps, encoder_.mi_estimate(),
                    encoder_.fano_bound(), encoder_.num_bins()));
  }
}

void Trainer::update_agent() {
  const FlushDenormals flush(options_.flush_denormals);
  for (int u = 0; u < options_.updates_per_step; ++u) {
    buffer_.sample(options_.batch_size, replay_rng_, sample_);
    encoder_.fill_latents(sample_, buffer_, options_.sample_latent);
    const MetricsView metrics = run_.agent->update(sample_.batch, update_rng_);
    ++summary_.updates;
    if (metric_names_.empty()) {
      for (const auto& m : metrics)
        metric_names_.emplace_back(m.name);
    }
    last_metrics_.clear();
    for (const auto& m : metrics)
      last_metrics_.emplace_back(std::string(m.name), m.value);
  }
}

void Trainer::finish_episode() {
  run_.sampler->observe(context_, episode_return_);
  last_return_ = episode_return_;
  buffer_.end_episode();
  episode_open_ = false;
  ++episodes_;
  // Only a trainable encoder's inner loop counts as encoder time (summary.json's phases).
  if (learning_ && encoder_.trainable()) {
    enter_phase(Phase::encoder_update);
    const bool window_grew = encoder_.after_episode(episode_length_, step_);
    enter_phase(Phase::collecting);
    if (window_grew)
      after_window_growth();
  }
  write_metrics_row();
}

std::shared_ptr<Encoder> Trainer::rebuild_encoder(int window) {
  ConfigNode& section = *config_.find("encoder");
  section.set("window", ConfigNode::scalar(std::to_string(window), section.location()),
              section.location());
  EncoderArgs args{obs_dim_, act_dim_, run_.context_space, seed_, options_.threads};
  ConfigNode copy = section;
  std::shared_ptr<Encoder> encoder = registry_->make_encoder(copy, args, "encoder");
  // The run's config records the window its encoder now has (a resume rebuilds it so).
  write_file_atomically(dir_ / "config.yaml", to_yaml(config_));
  return encoder;
}

void Trainer::after_window_growth() {
  make_policies();
  if (best_policy_.step >= 0 && log_) {
    log_(
        fmt::format("step {}: the kept policy of step {} is dropped (its encoder had the smaller "
                    "window)",
                    step_, best_policy_.step));
  }
  best_policy_ = KeptPolicy{};
}

void Trainer::write_metrics_row() {
  MetricsRow row;
  row.base = {std::to_string(step_), std::to_string(episodes_), format_metric(episode_return_),
              std::to_string(episode_length_)};
  for (double v : context_.values)
    row.base.push_back(format_metric(v));
  row.base.push_back(format_metric(metrics_.row_rate(elapsed_seconds(), step_)));
  row.base.push_back(std::to_string(summary_.updates));
  for (const auto& [name, value] : last_metrics_)
    row.agent.push_back(format_metric(value));
  row.encoder = encoder_.row_cells();
  metrics_.add(std::move(row));
  flush_metrics(false);
}

void Trainer::flush_metrics(bool final) {
  // The header names the agent's and the encoder's metrics, known after their first updates;
  // rows wait until then (or until the end of a run too short to update).
  const bool ready =
      final || (!metric_names_.empty() && !(encoder_.expects_updates() && encoder_.updates() == 0));
  // Built once, when the names are known: the columns never change after the header.
  if (ready && !metrics_header_) {
    metrics_header_.emplace();
    for (const auto& f : run_.context_space.features())
      metrics_header_->context_features.push_back(f.name);
    metrics_header_->agent_metrics = metric_names_;
    metrics_header_->encoder_columns = encoder_.column_names();
  }
  metrics_.flush(metrics_header_ ? *metrics_header_ : MetricsHeader{}, ready);
}

EvalResult Trainer::evaluate() {
  EvalResult result;
  result.step = step_;
  // The same resets at every evaluation: they compare, and a resumed run evaluates alike.
  Rng seeds(eval_seed_);
  PolicyEpisodes runner(*run_.eval_env, *eval_policy_);
  for (const Context& c : eval_contexts_)
    result.returns.push_back(runner.run(c, seeds.next_u64()));
  return result;
}

void Trainer::set_progress(std::function<void(const TrainProgress&)> report,
                           double interval_seconds) {
  progress_.set_report(std::move(report), interval_seconds);
}

void Trainer::report_progress(double now) {
  TrainProgress p;
  p.step = step_;
  p.total_steps = options_.total_steps;
  p.episodes = episodes_;
  p.elapsed_seconds = now;
  p.last_return = last_return_;
  p.mi_estimate = encoder_.checked_estimate();
  p.fano_bound = encoder_.fano_bound();
  p.beta = encoder_.beta();
  progress_.report(p, summary_.updates);
}

std::string Trainer::out_of_memory_message(Phase phase) const {
  std::string what;
  switch (phase) {
    case Phase::collecting:
      what = fmt::format(
          "collecting transitions (the replay buffer holds up to "
          "train.buffer_capacity = {} of them)",
          options_.buffer_capacity);
      break;
    case Phase::agent_update:
      what = fmt::format(
          "an agent update (train.batch_size = {}, and the agent's network "
          "sizes: agent.actor_hidden, agent.critic_hidden)",
          options_.batch_size);
      break;
    case Phase::encoder_update:
      what = fmt::format(
          "an encoder update (train.encoder_batch_size = {} windows of {} steps, "
          "and the encoder's sizes: encoder.hidden)",
          options_.encoder_batch_size, encoder_.window());
      break;
    case Phase::evaluation:
      what = fmt::format("an evaluation (train.eval_episodes = {})", options_.eval_episodes);
      break;
    case Phase::grid_evaluation:
      what = fmt::format(
          "the final evaluation (train.eval_grid = {}, train.eval_grid_episodes "
          "= {})",
          options_.eval_grid, options_.eval_grid_episodes);
      break;
    case Phase::saving:
      what = fmt::format(
          "writing the checkpoint or the model (the checkpoint holds the replay "
          "buffer: train.buffer_capacity = {})",
          options_.buffer_capacity);
      break;
  }
  return fmt::format("out of memory at step {} during {}; lower these sizes", step_, what);
}

TrainSummary Trainer::run() {
  try {
    return run_loop();
  } catch (const std::bad_alloc&) {
    // std::bad_alloc's type lives in the C++ runtime, not in the plugin that may have thrown it.
    throw Error(out_of_memory_message(phase_));
  }
}

TrainSummary Trainer::run_loop() {
  if (resumed_) {
    metrics_.truncate_to_checkpoint();
    tensorboard_.resume();
  } else {
    tensorboard_.start(config_);
  }
  write_file_atomically(dir_ / "config.yaml", to_yaml(config_));
  if (!resumed_) {
    // An --overwrite run's snapshots are its own, not a mixture with the run it replaces.
    std::error_code ec;
    fs::remove_all(dir_ / "snapshots", ec);
    if (ec) {
      throw Error((dir_ / "snapshots").string() +
                  ": cannot remove the snapshots of the run this one replaces: " + ec.message());
    }
  }
  start_ = std::chrono::steady_clock::now() -
           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
               std::chrono::duration<double>(elapsed_offset_));
  phase_start_ = std::chrono::steady_clock::now();
  if (options_.checkpoint_every > 0 && !resumed_)
    next_checkpoint_ = options_.checkpoint_every;
  while (step_ < options_.total_steps) {
    enter_phase(Phase::collecting);
    if (!episode_open_)
      start_episode();
    collect_step();
    if (result_.done())
      finish_episode();
    if (!learning_ && !in_warmup())
      end_warmup();
    enter_phase(Phase::agent_update);
    if (learning_)
      update_agent();
    const double now = elapsed_seconds();
    if (options_.eval_every > 0 && step_ % options_.eval_every == 0 &&
        step_ < options_.total_steps) {
      enter_phase(Phase::evaluation);
      summary_.evaluations.push_back(evaluate());
      consider_for_final_policy(summary_.evaluations.back());
      tensorboard_.add_evaluation(step_, summary_.evaluations.back().mean());
      if (log_) {
        log_(fmt::format("step {}/{}: evaluation return {:.1f}", step_, options_.total_steps,
                         summary_.evaluations.back().mean()));
      }
    }
    if (options_.snapshot_every > 0 && step_ % options_.snapshot_every == 0) {
      enter_phase(Phase::saving);
      // The state of this step (at the last step, the last policy, whatever final_policy keeps).
      save_model_folder(snapshot_folder(dir_, step_), config_, *run_.agent, encoder_.encoder());
    }
    if (progress_.due(now))
      report_progress(now);
    tensorboard_.maybe_flush(now);
    if (!episode_open_) {
      enter_phase(Phase::saving);
      if (stop_ != nullptr && stop_->load() != 0) {
        stop_interrupted();
        return summary_;
      }
      maybe_checkpoint();
    }
  }
  if (episode_open_) {
    // The budget ended mid-episode: keep the partial episode, without a row.
    buffer_.end_episode();
    episode_open_ = false;
  }
  flush_metrics(true);
  if (progress_.has_report())
    report_progress(elapsed_seconds());
  enter_phase(Phase::evaluation);
  summary_.evaluations.push_back(evaluate());
  tensorboard_.add_evaluation(step_, summary_.evaluations.back().mean());
  const std::optional<KeptPolicy> last_policy = settle_final_policy();
  enter_phase(Phase::grid_evaluation);
  evaluate_grid_at_end();
  summary_.total_steps = step_;
  summary_.episodes = episodes_;
  summary_.encoder_updates = encoder_.updates();
  summary_.encoder_window = encoder_.window();
  summary_.wall_seconds = elapsed_seconds();
  enter_phase(Phase::saving);
  save_run_model(dir_, config_, *run_.agent, encoder_.encoder());
  if (last_policy)  // the checkpoint trains on from the last state
    load_policy(*last_policy, "the last policy");
  write_checkpoint();  // a finished run can be extended: --resume with a larger total_steps
  // After the checkpoint: an extended run cuts these end records off and writes its own.
  tensorboard_.finish(step_, summary_.final_evaluation.mean(),
                      options_.eval_grid_episodes > 0 ? &summary_.grid : nullptr,
                      run_.context_space, to_yaml(config_));
  enter_phase(Phase::saving);  // the time of the saves above, into phase_seconds
  write_summary();
  if (log_) {
    log_(fmt::format("done: {} steps in {:.1f} s; final evaluation return {:.1f} over {} episodes",
                     step_, summary_.wall_seconds, summary_.final_evaluation.mean(),
                     summary_.final_evaluation.returns.size()));
  }
  return summary_;
}

void Trainer::stop_interrupted() {
  write_checkpoint();
  summary_.interrupted = true;
  summary_.total_steps = step_;
  summary_.episodes = episodes_;
  summary_.encoder_updates = encoder_.updates();
  if (log_) {
    log_(
        fmt::format("interrupted at step {}: checkpoint written to {}; continue with "
                    "`bcpo train --resume {}`",
                    step_, checkpoint_path(dir_).string(), dir_.string()));
  }
}

void Trainer::evaluate_grid_at_end() {
  summary_.in_dist_return = std::numeric_limits<double>::quiet_NaN();
  summary_.ood_return = std::numeric_limits<double>::quiet_NaN();
  if (options_.eval_grid_episodes <= 0)
    return;
  const GridSummary grid =
      evaluate_grid(*run_.eval_env, *run_.agent, encoder_.encoder(), run_.context_space,
                    make_context_grid(run_.context_space, options_.eval_grid),
                    options_.eval_grid_episodes, seed_, {}, run_.window);
  summary_.grid = grid;
  summary_.in_dist_return = grid.in_dist_return;
  summary_.ood_return = grid.ood_return;
  const std::string& backend = run_.eval_env->info().backend;
  write_eval_csv(dir_ / "eval.csv", run_.context_space, grid, backend);
  record_eval_summary(dir_ / "eval_summary.json", backend, options_.eval_grid, grid,
                      options_.eval_grid_episodes, seed_);
}

void Trainer::maybe_checkpoint() {
  if (options_.checkpoint_every <= 0 || step_ < next_checkpoint_ || step_ >= options_.total_steps)
    return;
  write_checkpoint();
  while (next_checkpoint_ <= step_)
    next_checkpoint_ += options_.checkpoint_every;
}

void Trainer::write_summary() const {
  const EvalResult& chosen = summary_.final_evaluation;
  std::ostringstream json;
  json << "{\n";
  json << "  \"backend\": " << json_string(run_.env->info().backend) << ",\n";
  json << "  \"task\": " << json_string(run_.env->info().task) << ",\n";
  json << "  \"total_steps\": " << summary_.total_steps << ",\n";
  json << "  \"episodes\": " << summary_.episodes << ",\n";
  json << "  \"updates\": " << summary_.updates << ",\n";
  json << "  \"encoder_updates\": " << summary_.encoder_updates << ",\n";
  json << "  \"warmup_end_step\": " << summary_.warmup_end_step << ",\n";
  json << "  \"encoder_window\": " << summary_.encoder_window << ",\n";
  json << "  \"wall_seconds\": " << json_number(summary_.wall_seconds, 10) << ",\n";
  json << "  \"threads\": " << options_.threads << ",\n";
  json << "  \"flush_denormals\": " << (options_.flush_denormals ? "true" : "false") << ",\n";
  json << "  \"phase_seconds\": {";
  for (std::size_t i = 0; i < kTrainPhaseNames.size(); ++i) {
    json << (i == 0 ? "" : ", ") << json_string(kTrainPhaseNames[i]) << ": "
         << json_number(summary_.phase_seconds[i], 6);
  }
  json << "},\n";
  json << "  \"steps_per_second\": "
       << json_number(static_cast<double>(summary_.total_steps) / summary_.wall_seconds, 10)
       << ",\n";
  json << "  \"final_eval_return\": " << json_number(chosen.mean(), 10) << ",\n";
  json << "  \"final_policy\": " << json_string(options_.keep_best_policy ? "best" : "last")
       << ",\n";
  json << "  \"final_policy_step\": " << chosen.step << ",\n";
  json << "  \"last_policy_eval_return\": " << json_number(summary_.evaluations.back().mean(), 10)
       << ",\n";
  json << "  \"in_dist_return\": " << json_number(summary_.in_dist_return, 10) << ",\n";
  json << "  \"ood_return\": " << json_number(summary_.ood_return, 10) << ",\n";
  // Which library provided each plugin, and its version: what a later eval needs to find the
  // same code (BCPO_PLUGIN_PATH is not part of the config).
  json << "  \"plugins\": {";
  for (std::size_t i = 0; i < run_.plugins.size(); ++i) {
    const RunPlugin& p = run_.plugins[i];
    json << (i ? ", " : "") << json_string(p.section) << ": {\"name\": " << json_string(p.name)
         << ", \"version\": " << json_string(p.version)
         << ", \"library\": " << json_string(p.library.string()) << "}";
  }
  json << "},\n";
  json << "  \"mi_estimate\": " << json_number(encoder_.mi_estimate(), 10) << ",\n";
  json << "  \"mi_heldout\": " << json_number(encoder_.mi_heldout(), 10) << ",\n";
  json << "  \"fano_bound\": " << json_number(encoder_.fano_bound(), 10) << ",\n";
  json << "  \"eval_returns\": [";
  for (std::size_t i = 0; i < chosen.returns.size(); ++i) {
    json << (i ? ", " : "") << json_number(chosen.returns[i], 10);
  }
  json << "],\n  \"evaluations\": [";
  for (std::size_t i = 0; i < summary_.evaluations.size(); ++i) {
    json << (i ? ", " : "") << "{\"step\": " << summary_.evaluations[i].step
         << ", \"mean_return\": " << json_number(summary_.evaluations[i].mean(), 10) << "}";
  }
  json << "],\n  \"warnings\": [";
  for (std::size_t i = 0; i < warnings_.size(); ++i)
    json << (i ? ", " : "") << json_string(warnings_[i]);
  json << "]\n}\n";
  // Written whole to a temporary file and renamed: a reader never sees half a summary.
  write_file_atomically(dir_ / "summary.json", json.str());
}

}  // namespace bcpo
