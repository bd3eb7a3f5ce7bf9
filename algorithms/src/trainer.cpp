#include "bcpo/trainer.hpp"

#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>

#include <fmt/core.h>

#include "bcpo/error.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

std::string location_of(const ConfigNode& root, const char* key) {
  const auto* e = root.find_entry(key);
  return e ? e->key_location.str() : root.location().str();
}

std::string format_double(double v) {
  if (!std::isfinite(v))
    return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  return fmt::format("{:.6g}", v);
}

std::string json_number(double v) {
  return std::isfinite(v) ? fmt::format("{:.10g}", v) : "null";
}

}  // namespace

TrainOptions TrainOptions::from_config(const ConfigNode& root) {
  TrainOptions o;
  const ConfigSection train(*root.find("train"), "train");
  o.total_steps = train.integer("total_steps");
  o.warmup_steps = train.integer("warmup_steps");
  o.batch_size = static_cast<int>(train.integer("batch_size"));
  o.buffer_capacity = train.integer("buffer_capacity");
  o.updates_per_step = static_cast<int>(train.integer("updates_per_step"));
  o.eval_every = train.integer("eval_every");
  o.eval_episodes = static_cast<int>(train.integer("eval_episodes"));
  o.log_every_seconds = train.number("log_every_seconds");
  if (o.batch_size > o.warmup_steps && o.warmup_steps < o.total_steps) {
    train.fail("batch_size", "a batch of " + std::to_string(o.batch_size) +
                                 " is larger than the buffer's content at the first update (" +
                                 std::to_string(o.warmup_steps) +
                                 " warm-up transitions): raise train.warmup_steps or lower "
                                 "train.batch_size");
  }
  if (o.batch_size > o.buffer_capacity) {
    train.fail("batch_size",
               "is larger than train.buffer_capacity (" + std::to_string(o.buffer_capacity) + ")");
  }
  return o;
}

double EvalResult::mean() const {
  if (returns.empty())
    return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(returns.begin(), returns.end(), 0.0) / static_cast<double>(returns.size());
}

fs::path prepare_run_dir(const ConfigNode& resolved, const std::optional<fs::path>& out,
                         bool overwrite) {
  fs::path dir;
  if (out) {
    dir = *out;
  } else {
    dir =
        fs::path("runs") / resolved.find("name")->text() / ("seed" + resolved.find("seed")->text());
  }
  if (fs::exists(dir / "metrics.csv") && !overwrite) {
    throw Error(dir.string() +
                ": already holds a run (metrics.csv); choose another --out or pass "
                "--overwrite");
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw Error(dir.string() + ": cannot create the run folder: " + ec.message());
  return dir;
}

Trainer::Trainer(ConfigNode resolved, RunComponents run, fs::path run_dir,
                 std::function<void(const std::string&)> log)
    : config_(std::move(resolved)),
      run_(std::move(run)),
      dir_(std::move(run_dir)),
      log_(std::move(log)),
      options_(TrainOptions::from_config(config_)),
      buffer_(static_cast<int>(run_.env->info().observation_space.dim()),
              static_cast<int>(run_.env->info().action_space.dim()), options_.buffer_capacity),
      env_rng_(0),
      action_rng_(0),
      replay_rng_(0),
      update_rng_(0),
      context_rng_(0) {
  if (!run_.agent) {
    throw ConfigError(config_.location().str() +
                      ": the config has no 'agent' section; training "
                      "needs one (e.g. agent: {name: sac})");
  }
  const auto seed = static_cast<std::uint64_t>(*parse_integer(*config_.find("seed")));
  // One stream per purpose: a change in one component's draws leaves the others' alone.
  env_rng_ = Rng::derive(seed, "env");
  action_rng_ = Rng::derive(seed, "actions");
  replay_rng_ = Rng::derive(seed, "replay");
  update_rng_ = Rng::derive(seed, "updates");
  context_rng_ = Rng::derive(seed, "contexts");
  run_.env->seed(env_rng_.next_u64());
  run_.eval_env->seed(Rng::derive(seed, "eval-env").next_u64());
  Rng eval_contexts = Rng::derive(seed, "eval-contexts");
  for (int i = 0; i < options_.eval_episodes; ++i) {
    eval_contexts_.push_back(run_.sampler->sample(eval_contexts));
  }
  action_.resize(run_.env->info().action_space.dim());
  const int latent_dim = run_.encoder ? run_.encoder->latent_dim() : 0;
  if (run_.encoder && run_.encoder->window_length() > 0) {
    throw ConfigError(location_of(config_, "encoder") + ": encoder '" +
                      config_.find("encoder")->find("name")->text() +
                      "' reads observation windows, which needs the BCPO trainer (not built "
                      "yet); this loop runs encoders without a window: dr and oracle");
  }
  latent_.resize(latent_dim);
  sample_.batch.latents.resize(latent_dim, options_.batch_size);
}

void Trainer::encode_contexts(const Eigen::MatrixXf& contexts, Eigen::MatrixXf& mean) {
  // Encoders without a window (dr, oracle) see only the context, normalized over the train
  // range (one column per sample); z is the mean of q(z | c).
  no_windows_.steps.resize(0, contexts.cols());
  no_windows_.mask.resize(0, contexts.cols());
  run_.encoder->encode(no_windows_, contexts, mean, latent_log_std_);
}

Eigen::VectorXf Trainer::latent_of(const Context& context) {
  if (!run_.encoder || latent_.size() == 0)
    return Eigen::VectorXf(0);
  // Separate buffers from the batch path, so neither reallocates when the other runs.
  episode_context_.resize(static_cast<Eigen::Index>(run_.context_space.size()), 1);
  run_.context_space.normalize_into(context, episode_context_.data());
  encode_contexts(episode_context_, episode_latent_);
  return episode_latent_.col(0);
}

void Trainer::start_episode() {
  context_ = run_.sampler->sample(context_rng_);
  run_.env->set_context(context_);
  run_.env->reset(observation_);
  buffer_.begin_episode(context_, run_.sampler->probability(context_));
  latent_ = latent_of(context_);
  episode_return_ = 0;
  episode_length_ = 0;
}

void Trainer::collect_step() {
  const BoxSpace& space = run_.env->info().action_space;
  if (step_ < options_.warmup_steps) {
    for (std::size_t i = 0; i < action_.size(); ++i) {
      action_[i] = static_cast<float>(action_rng_.uniform(space.low[i], space.high[i]));
    }
  } else {
    run_.agent->act({observation_.data(), static_cast<std::size_t>(observation_.size())},
                    {latent_.data(), static_cast<std::size_t>(latent_.size())}, false, action_rng_,
                    action_);
  }
  run_.env->step(action_, result_);
  buffer_.add({observation_.data(), static_cast<std::size_t>(observation_.size())}, action_,
              result_.reward,
              {result_.observation.data(), static_cast<std::size_t>(result_.observation.size())},
              result_.terminated);
  episode_return_ += result_.reward;
  ++episode_length_;
  observation_ = result_.observation;
  ++step_;
}

void Trainer::update_agent() {
  for (int u = 0; u < options_.updates_per_step; ++u) {
    buffer_.sample(options_.batch_size, replay_rng_, sample_);
    if (latent_.size() > 0) {
      // z is recomputed from each transition's episode, never stored in the buffer.
      context_matrix_.resize(static_cast<Eigen::Index>(run_.context_space.size()),
                             options_.batch_size);
      for (int b = 0; b < options_.batch_size; ++b) {
        run_.context_space.normalize_into(buffer_.context_of(sample_.episode_ids[b]),
                                          context_matrix_.col(b).data());
      }
      encode_contexts(context_matrix_, sample_.batch.latents);
    } else {
      sample_.batch.latents.resize(0, options_.batch_size);
    }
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
  buffer_.end_episode();
  ++episodes_;
  write_metrics_row();
}

void Trainer::write_metrics_row() {
  const double now =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double interval = now - last_row_time_;
  const double steps_per_second =
      interval > 0 ? static_cast<double>(step_ - last_row_step_) / interval : 0.0;
  last_row_time_ = now;
  last_row_step_ = step_;
  std::vector<std::string> row{std::to_string(step_), std::to_string(episodes_),
                               format_double(episode_return_), std::to_string(episode_length_)};
  for (double v : context_.values)
    row.push_back(format_double(v));
  row.push_back(format_double(steps_per_second));
  row.push_back(std::to_string(summary_.updates));
  std::vector<std::string> metrics;
  for (const auto& [name, value] : last_metrics_)
    metrics.push_back(format_double(value));
  for (auto& m : metrics)
    row.push_back(m);
  pending_rows_.push_back(std::move(row));
  flush_rows(false);
}

void Trainer::flush_rows(bool final) {
  // The header names the agent's metrics, known after the first update; rows wait until then
  // (or until the end of a run too short to update).
  if (!header_written_ && metric_names_.empty() && !final)
    return;
  const fs::path path = dir_ / "metrics.csv";
  std::ofstream out(path, header_written_ ? std::ios::app : std::ios::trunc);
  if (!header_written_) {
    out << "step,episode,return,length";
    for (const auto& f : run_.context_space.features())
      out << ",context_" << f.name;
    out << ",steps_per_second,updates";
    for (const auto& name : metric_names_)
      out << ',' << name;
    out << '\n';
    header_written_ = true;
  }
  const std::size_t columns = 6 + run_.context_space.size() + metric_names_.size();
  for (const auto& r : pending_rows_) {
    for (std::size_t i = 0; i < r.size(); ++i)
      out << (i ? "," : "") << r[i];
    // Rows from before the first update have no metrics: pad them.
    for (std::size_t i = r.size(); i < columns; ++i)
      out << ',';
    out << '\n';
  }
  pending_rows_.clear();
  if (!out)
    throw Error(path.string() + ": write failed");
}

EvalResult Trainer::evaluate() {
  EvalResult result;
  result.step = step_;
  Eigen::VectorXf obs;
  StepResult r;
  std::vector<float> action(action_.size());
  Rng unused(0);  // deterministic actions draw nothing
  for (const Context& c : eval_contexts_) {
    run_.eval_env->set_context(c);
    run_.eval_env->reset(obs);
    const Eigen::VectorXf z = latent_of(c);
    double total = 0;
    for (;;) {
      run_.agent->act({obs.data(), static_cast<std::size_t>(obs.size())},
                      {z.data(), static_cast<std::size_t>(z.size())}, true, unused, action);
      run_.eval_env->step(action, r);
      total += r.reward;
      obs = r.observation;
      if (r.done())
        break;
    }
    result.returns.push_back(total);
  }
  return result;
}

TrainSummary Trainer::run() {
  {
    std::ofstream config(dir_ / "config.yaml");
    config << to_yaml(config_);
    if (!config)
      throw Error((dir_ / "config.yaml").string() + ": write failed");
  }
  start_ = std::chrono::steady_clock::now();
  start_episode();
  while (step_ < options_.total_steps) {
    collect_step();
    if (step_ >= options_.warmup_steps)
      update_agent();
    if (result_.done()) {
      finish_episode();
      if (step_ < options_.total_steps)
        start_episode();
    }
    const double now =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (options_.eval_every > 0 && step_ % options_.eval_every == 0 &&
        step_ < options_.total_steps) {
      summary_.evaluations.push_back(evaluate());
      if (log_) {
        log_(fmt::format("step {}/{}: evaluation return {:.1f}", step_, options_.total_steps,
                         summary_.evaluations.back().mean()));
      }
    }
    if (log_ && now - last_log_time_ >= options_.log_every_seconds) {
      last_log_time_ = now;
      log_(fmt::format("step {}/{} ({:.0f}%): {:.0f} steps/s, {} episodes, last return {:.1f}",
                       step_, options_.total_steps, 100.0 * step_ / options_.total_steps,
                       step_ / now, episodes_, episode_return_));
    }
  }
  if (!result_.done()) {
    // The budget ended mid-episode: keep the partial episode, without a row.
    buffer_.end_episode();
  }
  flush_rows(true);
  summary_.evaluations.push_back(evaluate());
  summary_.total_steps = step_;
  summary_.episodes = episodes_;
  summary_.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  write_summary();
  if (log_) {
    log_(fmt::format("done: {} steps in {:.1f} s; final evaluation return {:.1f} over {} episodes",
                     step_, summary_.wall_seconds, summary_.evaluations.back().mean(),
                     summary_.evaluations.back().returns.size()));
  }
  return summary_;
}

void Trainer::write_summary() const {
  const EvalResult& last = summary_.evaluations.back();
  std::ostringstream json;
  json << "{\n";
  json << "  \"total_steps\": " << summary_.total_steps << ",\n";
  json << "  \"episodes\": " << summary_.episodes << ",\n";
  json << "  \"updates\": " << summary_.updates << ",\n";
  json << "  \"wall_seconds\": " << json_number(summary_.wall_seconds) << ",\n";
  json << "  \"steps_per_second\": "
       << json_number(static_cast<double>(summary_.total_steps) / summary_.wall_seconds) << ",\n";
  json << "  \"final_eval_return\": " << json_number(last.mean()) << ",\n";
  json << "  \"eval_returns\": [";
  for (std::size_t i = 0; i < last.returns.size(); ++i) {
    json << (i ? ", " : "") << json_number(last.returns[i]);
  }
  json << "],\n  \"evaluations\": [";
  for (std::size_t i = 0; i < summary_.evaluations.size(); ++i) {
    json << (i ? ", " : "") << "{\"step\": " << summary_.evaluations[i].step
         << ", \"mean_return\": " << json_number(summary_.evaluations[i].mean()) << "}";
  }
  json << "]\n}\n";
  // Written whole to a temporary file and renamed: a reader never sees half a summary.
  const fs::path path = dir_ / "summary.json";
  const fs::path tmp = dir_ / "summary.json.tmp";
  {
    std::ofstream out(tmp);
    out << json.str();
    if (!out)
      throw Error(tmp.string() + ": write failed");
  }
  fs::rename(tmp, path);
}

}  // namespace bcpo
