#include "bcpo/trainer.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <new>
#include <numeric>
#include <sstream>

#include <fmt/core.h>
#include <fmt/format.h>

#include "bcpo/error.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/float_mode.hpp"
#include "bcpo/io.hpp"
#include "bcpo/run_model.hpp"

namespace bcpo {

namespace fs = std::filesystem;

namespace {

constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

// Physical memory (infinite when the system does not say).
double machine_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page_size = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page_size > 0 ? static_cast<double>(pages) * static_cast<double>(page_size)
                                    : std::numeric_limits<double>::infinity();
}

std::string format_double(double v) {
  if (!std::isfinite(v))
    return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  return fmt::format("{:.6g}", v);
}

}  // namespace

// "1h02m", "3m05s", "42s".
std::string format_duration(double seconds) {
  const auto s = static_cast<long long>(std::max(0.0, seconds) + 0.5);
  if (s >= 3600)
    return fmt::format("{}h{:02d}m", s / 3600, static_cast<int>((s % 3600) / 60));
  if (s >= 60)
    return fmt::format("{}m{:02d}s", s / 60, static_cast<int>(s % 60));
  return fmt::format("{}s", s);
}

namespace {
// The final evaluation's grid, read as the trainer reads it at the run's end: a bad one fails
// at the start (and in `bcpo config check`), naming train.eval_grid.
void check_eval_grid(const ContextSpace& space, const TrainOptions& options,
                     const ConfigSection& train) {
  if (options.eval_grid_episodes <= 0)
    return;
  try {
    make_context_grid(space, options.eval_grid);
  } catch (const Error& e) {
    train.fail("eval_grid", e.what());
  }
}
}  // namespace

TrainOptions TrainOptions::from_config(const ConfigNode& root) {
  TrainOptions o;
  const ConfigSection train(*root.find("train"), "train");
  o.total_steps = train.integer("total_steps");
  o.warmup_steps = train.integer("warmup_steps");
  o.warmup_episodes = train.integer("warmup_episodes");
  o.batch_size = train.count("batch_size");
  o.buffer_capacity = train.integer("buffer_capacity");
  o.updates_per_step = train.count("updates_per_step");
  o.threads = train.count("threads");
  o.flush_denormals = train.boolean("flush_denormals");
  o.eval_every = train.integer("eval_every");
  o.checkpoint_every = train.integer("checkpoint_every");
  o.snapshot_every = train.integer("snapshot_every");
  o.eval_episodes = train.count("eval_episodes");
  o.keep_best_policy = train.string("final_policy") == "best";
  o.eval_grid = train.string("eval_grid");
  o.eval_grid_episodes = train.count("eval_grid_episodes");
  o.log_every_seconds = train.number("log_every_seconds");
  o.encoder_pretrain_steps = train.integer("encoder_pretrain_steps");
  o.encoder_updates = train.count("encoder_updates");
  o.encoder_updates_per_steps = train.integer("encoder_updates_per_steps");
  o.encoder_batch_size = train.count("encoder_batch_size");
  o.recent_episodes = train.count("recent_episodes");
  o.importance_clip = train.number("importance_clip");
  o.partial_windows = train.number("partial_windows");
  o.beta_start = train.number("beta_start");
  o.beta_end = train.number("beta_end");
  o.beta_anneal_steps = train.integer("beta_anneal_steps");
  o.sample_latent = train.string("latent") == "sample";
  o.mi_bins = train.count("mi_bins");
  o.fano_delta = train.number("fano_delta");
  o.window_patience = train.count("window_patience");
  if (o.batch_size > o.warmup_steps && o.warmup_steps < o.total_steps) {
    train.fail("batch_size", "a batch of " + std::to_string(o.batch_size) +
                                 " is larger than the buffer's content at the first update (" +
                                 std::to_string(o.warmup_steps) +
                                 " warm-up transitions): raise train.warmup_steps or lower "
                                 "train.batch_size");
  }
  // Each snapshot is a model folder (megabytes): a typo such as snapshot_every=1 would fill
  // the disk.
  constexpr std::int64_t kMaxSnapshots = 1000;
  if (o.snapshot_every > 0 && o.total_steps / o.snapshot_every > kMaxSnapshots) {
    train.fail("snapshot_every",
               fmt::format("would write {} snapshots of the model over {} steps "
                           "(at most {}): take a larger interval",
                           o.total_steps / o.snapshot_every, o.total_steps, kMaxSnapshots));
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
  std::error_code ec;
  if (!overwrite) {
    for (const char* file : {"metrics.csv", "config.yaml", "summary.json", "checkpoint.bcpo"}) {
      if (fs::exists(dir / file, ec)) {
        throw Error(fmt::format(
            "{}: already holds a run ({}); {}choose another --out or pass --overwrite",
            dir.string(), file,
            std::string(file) == "checkpoint.bcpo" && !fs::exists(dir / "summary.json", ec)
                ? fmt::format("continue it with `bcpo train --resume {}`, ", dir.string())
                : ""));
      }
    }
  }
  if (!overwrite && fs::is_directory(dir, ec)) {
    // A folder that holds other things than a run's files and logs (a config folder, the
    // working directory): the run's files would be mixed into it. A log the shell opened in
    // the folder before the run started (`> DIR/train.log`) is the run's.
    const auto a_runs_own = [](const std::string& name) {
      static const char* const kOwn[] = {"grid_run.json", ".bcpo.lock", "model", "snapshots",
                                         "log.txt"};
      for (const char* own : kOwn) {
        if (name == own)
          return true;
      }
      const auto ends_with = [&](std::string_view tail) {
        return name.size() > tail.size() &&
               name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
      };
      return name.rfind("eval", 0) == 0 || name.rfind("embedding", 0) == 0 || ends_with(".tmp") ||
             ends_with(".log") || ends_with(".out") || ends_with(".err");
    };
    std::vector<std::string> foreign;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!a_runs_own(name))
        foreign.push_back(name);
    }
    if (!foreign.empty()) {
      std::sort(foreign.begin(), foreign.end());
      const std::size_t shown = std::min<std::size_t>(foreign.size(), 3);
      throw Error(fmt::format(
          "{}: holds files that are not a run's ({}{}); train into a new or empty folder, or "
          "pass --overwrite to write the run beside them",
          dir.string(),
          fmt::join(foreign.begin(), foreign.begin() + static_cast<std::ptrdiff_t>(shown), ", "),
          foreign.size() > shown ? fmt::format(" and {} more", foreign.size() - shown) : ""));
    }
  }
  fs::create_directories(dir, ec);
  if (ec)
    throw Error(dir.string() + ": cannot create the run folder: " + ec.message());
  return dir;
}

RunDirLock::RunDirLock(const fs::path& dir) {
  const fs::path file = dir / ".bcpo.lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(file.string() + ": cannot open the run folder's lock: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char holder[32] = {0};
    const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
    ::close(fd_);
    fd_ = -1;
    std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' '))
      pid.pop_back();
    throw Error(
        fmt::format("{}: another bcpo{} is writing this run folder; wait for it to end, "
                    "or use another --out",
                    dir.string(), pid.empty() ? "" : " (pid " + pid + ")"));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message above: a lock without it still excludes.
  }
}

RunDirLock::~RunDirLock() {
  if (fd_ >= 0)
    ::close(fd_);  // releases the lock
}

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
      buffer_(static_cast<int>(run_.env->info().observation_space.dim()),
              static_cast<int>(run_.env->info().action_space.dim()), options_.buffer_capacity),
      obs_dim_(static_cast<int>(run_.env->info().observation_space.dim())),
      act_dim_(static_cast<int>(run_.env->info().action_space.dim())) {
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
  encoder_rng_ = Rng::derive(seed, "encoder");
  latent_rng_ = Rng::derive(seed, "latents");
  eval_seed_ = Rng::derive(seed, "eval-env").next_u64();
  if (run_.encoder) {
    latent_dim_ = run_.encoder->latent_dim();
    window_ = run_.encoder->window_length();
    trainable_encoder_ = run_.encoder->trainable();
  }
  // Window encoders declare auto_window / max_window (validated, defaults filled in).
  if (const ConfigNode* section = config_.find("encoder")) {
    const ConfigNode* auto_window = section->find("auto_window");
    const ConfigNode* max_window = section->find("max_window");
    auto_window_ = auto_window && auto_window->text() == "true";
    max_window_ = max_window ? static_cast<int>(*parse_integer(*max_window)) : 0;
  }
  Rng eval_contexts = Rng::derive(seed, "eval-contexts");
  for (int i = 0; i < options_.eval_episodes; ++i) {
    eval_contexts_.push_back(sample_context(eval_contexts));
  }
  check_eval_grid(run_.context_space, options_, ConfigSection(*config_.find("train"), "train"));
  action_.resize(act_dim_);
  if (auto_window_ && registry_ == nullptr)
    throw Error("encoder.auto_window needs the trainer to rebuild the encoder (no registry)");
  policy_ = std::make_unique<ContextualPolicy>(run_.agent.get(), run_.encoder.get(),
                                               run_.context_space, obs_dim_, act_dim_);
  eval_policy_ = std::make_unique<ContextualPolicy>(run_.agent.get(), run_.encoder.get(),
                                                    run_.context_space, obs_dim_, act_dim_);
  sample_.batch.latents.resize(latent_dim_, options_.batch_size);

  // Context bins of the I(C; Z) estimate: the varied real features' train ranges cut evenly,
  // about mi_bins cells in all; a categorical feature has a bin per category of its range.
  std::size_t real_features = 0;
  int category_cells = 1;
  for (std::size_t i = 0; i < run_.context_space.size(); ++i) {
    const ContextFeature& f = run_.context_space[i];
    if (f.categorical()) {
      const int k = static_cast<int>(f.categories_in(f.train).size());
      if (k > 1) {
        active_features_.push_back(i);
        category_cells *= k;
      }
    } else if (f.train.width() > 0) {
      active_features_.push_back(i);
      ++real_features;
    }
  }
  if (!active_features_.empty()) {
    const double per = real_features == 0
                           ? 1.0
                           : std::pow(static_cast<double>(options_.mi_bins) / category_cells,
                                      1.0 / static_cast<double>(real_features));
    const int real_bins = std::max(2, static_cast<int>(std::lround(per)));
    num_bins_ = 1;
    for (std::size_t i : active_features_) {
      const ContextFeature& f = run_.context_space[i];
      const int bins =
          f.categorical() ? static_cast<int>(f.categories_in(f.train).size()) : real_bins;
      bins_of_feature_.push_back(bins);
      num_bins_ *= bins;
    }
  }
  fano_bound_ =
      (1.0 - options_.fano_delta) * std::log(static_cast<double>(num_bins_)) - std::log(2.0);
} catch (const std::bad_alloc&) {
  throw Error(
      "out of memory while setting up the run: its sizes come from train.buffer_capacity, "
      "train.eval_episodes, train.batch_size and the plugins' network sizes; lower them");
}

double Trainer::beta_at(std::int64_t step) const {
  const std::int64_t span = options_.beta_anneal_steps > 0
                                ? options_.beta_anneal_steps
                                : std::max<std::int64_t>(options_.total_steps - learning_start_, 1);
  const double progress =
      std::clamp(static_cast<double>(step - learning_start_) / static_cast<double>(span), 0.0, 1.0);
  return options_.beta_start + (options_.beta_end - options_.beta_start) * progress;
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
  if (window_ > 0) {
    if (cache_.empty())
      cache_first_id_ = id;
    cache_.emplace_back();
  }
  policy_->begin(context_, options_.sample_latent, latent_rng_);
  episode_return_ = 0;
  episode_length_ = 0;
}

void Trainer::collect_step() {
  const BoxSpace& space = run_.env->info().action_space;
  if (!learning_) {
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
  learning_start_ = step_;
  summary_.warmup_end_step = step_;
  if (trainable_encoder_ && options_.encoder_pretrain_steps > 0) {
    pretrain_encoder(options_.encoder_pretrain_steps);
    if (log_) {
      log_(fmt::format(
          "step {}: warm-up over ({} episodes); encoder pretrained for {} updates, "
          "I(C;Z) estimate {:.3f} nats (Fano bound {:.3f}, {} bins)",
          step_, episodes_, options_.encoder_pretrain_steps, mi_estimate_, fano_bound_, num_bins_));
    }
  }
}

void Trainer::fill_batch_latents() {
  const int batch = options_.batch_size;
  if (latent_dim_ == 0) {
    sample_.batch.latents.resize(0, batch);
    return;
  }
  const auto context_rows = static_cast<Eigen::Index>(run_.context_space.size());
  if (window_ == 0) {
    // Window-free encoders (oracle) see the context, normalized over the train range; z is the
    // mean of q(z | c).
    context_matrix_.resize(context_rows, batch);
    for (int b = 0; b < batch; ++b) {
      run_.context_space.normalize_into(buffer_.context_of(sample_.episode_ids[b]),
                                        context_matrix_.col(b).data());
    }
    no_windows_.steps.resize(0, batch);
    no_windows_.mask.resize(0, batch);
    run_.encoder->encode(no_windows_, context_matrix_, sample_.batch.latents, latent_log_std_);
    return;
  }
  // Window encoders: drop the entries of evicted episodes, encode the stale ones of this batch
  // in one call, then read every sample's z from the cache.
  const std::int64_t oldest = buffer_.episode_id(0);
  while (!cache_.empty() && cache_first_id_ < oldest) {
    cache_.pop_front();
    ++cache_first_id_;
  }
  stale_ids_.clear();
  for (int b = 0; b < batch; ++b) {
    const std::int64_t id = sample_.episode_ids[b];
    CachedLatent& entry = cache_[static_cast<std::size_t>(id - cache_first_id_)];
    const int want = std::min(window_, buffer_.length_of(id));
    if (entry.version != encoder_version_ || entry.steps != want) {
      entry.version = encoder_version_;
      entry.steps = want;  // marks it pending, so a repeated id is encoded once
      stale_ids_.push_back(id);
    }
  }
  if (!stale_ids_.empty()) {
    const auto n = static_cast<Eigen::Index>(stale_ids_.size());
    stale_windows_.steps.resize(static_cast<Eigen::Index>(window_) * (2 * obs_dim_ + act_dim_), n);
    stale_windows_.mask.resize(window_, n);
    stale_contexts_.resize(context_rows, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      buffer_.fill_window(stale_ids_[j], window_, window_, stale_windows_, j);
      run_.context_space.normalize_into(buffer_.context_of(stale_ids_[j]),
                                        stale_contexts_.col(j).data());
    }
    run_.encoder->encode(stale_windows_, stale_contexts_, stale_mean_, stale_log_std_);
    for (Eigen::Index j = 0; j < n; ++j) {
      CachedLatent& entry = cache_[static_cast<std::size_t>(stale_ids_[j] - cache_first_id_)];
      entry.mean = stale_mean_.col(j);
      entry.log_std = stale_log_std_.col(j);
    }
  }
  sample_.batch.latents.resize(latent_dim_, batch);
  for (int b = 0; b < batch; ++b) {
    const CachedLatent& entry =
        cache_[static_cast<std::size_t>(sample_.episode_ids[b] - cache_first_id_)];
    auto z = sample_.batch.latents.col(b);
    z = entry.mean;
    if (options_.sample_latent) {
      // Fresh noise per batch: the same distribution as re-encoding and sampling each batch.
      for (int d = 0; d < latent_dim_; ++d)
        z[d] += std::exp(entry.log_std[d]) * static_cast<float>(latent_rng_.normal());
    }
  }
}

void Trainer::update_agent() {
  const FlushDenormals flush(options_.flush_denormals);
  for (int u = 0; u < options_.updates_per_step; ++u) {
    buffer_.sample(options_.batch_size, replay_rng_, sample_);
    fill_batch_latents();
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

int Trainer::context_bin(const Context& context) const {
  int cell = 0;
  for (std::size_t k = 0; k < active_features_.size(); ++k) {
    const std::size_t i = active_features_[k];
    const int bins = bins_of_feature_[k];
    const Range& r = run_.context_space[i].train;
    // A categorical's categories in its train range are the consecutive indices from r.low.
    const double offset = context.values[i] - r.low;
    const int raw = run_.context_space[i].categorical()
                        ? static_cast<int>(offset)
                        : static_cast<int>(std::floor(offset / r.width() * bins));
    const int bin = std::clamp(raw, 0, bins - 1);
    cell = cell * bins + bin;
  }
  return cell;
}

void Trainer::collect_recent_episodes() {
  // The newest M episodes with at least one step (the one being collected included when the
  // warm-up ended inside it), with what every batch of this inner loop reads of them: the buffer
  // and the sampler do not change until the loop ends.
  recent_.clear();
  for (std::size_t i = buffer_.episode_count();
       i-- > 0 && static_cast<int>(recent_.size()) < options_.recent_episodes;) {
    const std::int64_t id = buffer_.episode_id(i);
    const int length = buffer_.length_of(id);
    if (length == 0)
      continue;
    const Context& context = buffer_.context_of(id);
    const double then = buffer_.sampler_probability_of(id);
    const double w = then > 0 ? run_.sampler->probability(context) / then : 1.0;
    const double eps = options_.importance_clip;
    recent_.push_back({id, length, context_bin(context),
                       static_cast<float>(std::clamp(w, 1.0 - eps, 1.0 + eps))});
  }
  if (recent_.empty())
    throw Error("trainer: no episode with a step to train the encoder on");
  recent_contexts_.resize(static_cast<Eigen::Index>(run_.context_space.size()),
                          static_cast<Eigen::Index>(recent_.size()));
  for (std::size_t j = 0; j < recent_.size(); ++j) {
    run_.context_space.normalize_into(buffer_.context_of(recent_[j].id),
                                      recent_contexts_.col(static_cast<Eigen::Index>(j)).data());
  }
}

void Trainer::build_encoder_batch() {
  const int batch = options_.encoder_batch_size;
  const int k = window_;
  const Eigen::Index step_rows = static_cast<Eigen::Index>(k) * (2 * obs_dim_ + act_dim_);
  EncoderBatch& e = encoder_batch_;
  e.windows.steps.resize(step_rows, batch);
  e.windows.mask.resize(k, batch);
  const bool positives = run_.encoder->needs_positives();
  if (positives) {
    e.positives.steps.resize(step_rows, batch);
    e.positives.mask.resize(k, batch);
  } else {
    e.positives.steps.resize(0, 0);
    e.positives.mask.resize(0, 0);
  }
  e.contexts.resize(static_cast<Eigen::Index>(run_.context_space.size()), batch);
  e.context_bins.resize(batch);
  e.num_bins = num_bins_;
  e.weights.resize(batch);
  e.observations.resize(obs_dim_, batch);
  e.actions.resize(act_dim_, batch);
  e.next_observations.resize(obs_dim_, batch);
  for (int b = 0; b < batch; ++b) {
    const std::size_t pick = encoder_rng_.below(recent_.size());
    const RecentEpisode& episode = recent_[pick];
    const std::int64_t id = episode.id;
    const int length = episode.length;
    int steps = k;
    if (k > 1 && options_.partial_windows > 0 && encoder_rng_.uniform() < options_.partial_windows)
      steps = 1 + static_cast<int>(encoder_rng_.below(static_cast<std::uint64_t>(k - 1)));
    buffer_.fill_window(id, k, steps, e.windows, b);
    const int bin = episode.bin;
    if (positives) {
      if (length >= 2 * k) {
        // Another window of the same episode, disjoint from O_k: the same dynamics.
        const int first =
            k +
            static_cast<int>(encoder_rng_.below(static_cast<std::uint64_t>(length - 2 * k + 1)));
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
        buffer_.fill_window(other, k, k, e.positives, b);
      }
    }
    e.contexts.col(b) = recent_contexts_.col(static_cast<Eigen::Index>(pick));
    e.context_bins[b] = bin;
    e.weights[b] = episode.weight;
    const int step = static_cast<int>(encoder_rng_.below(static_cast<std::uint64_t>(length)));
    buffer_.fill_transition(id, step, e.observations, e.actions, e.next_observations, b);
  }
}

void Trainer::update_encoder(int updates, double beta) {
  if (updates <= 0)
    return;
  const Phase caller_phase = phase_;
  enter_phase(Phase::encoder_update);
  const FlushDenormals flush(options_.flush_denormals);
  std::fill(encoder_metric_sums_.begin(), encoder_metric_sums_.end(), 0.0);
  double loss_sum = 0, rate_sum = 0, mi_sum = 0;
  collect_recent_episodes();
  for (int u = 0; u < updates; ++u) {
    build_encoder_batch();
    const EncoderUpdate result = run_.encoder->update(encoder_batch_, beta, encoder_rng_);
    if (!encoder_update_checked_)
      check_encoder_update(result);
    if (encoder_metric_names_.empty()) {
      for (const auto& m : result.metrics)
        encoder_metric_names_.emplace_back(m.name);
      encoder_metric_sums_.assign(result.metrics.size(), 0.0);
    }
    for (std::size_t i = 0; i < result.metrics.size() && i < encoder_metric_sums_.size(); ++i)
      encoder_metric_sums_[i] += result.metrics[i].value;
    loss_sum += result.loss;
    rate_sum += result.rate;
    mi_sum += result.mi_estimate;
  }
  encoder_metrics_.resize(encoder_metric_sums_.size());
  for (std::size_t i = 0; i < encoder_metric_sums_.size(); ++i)
    encoder_metrics_[i] = encoder_metric_sums_[i] / updates;
  // NaN (not reported) stays NaN.
  encoder_loss_ = loss_sum / updates;
  encoder_rate_ = rate_sum / updates;
  mi_estimate_ = mi_sum / updates;
  summary_.encoder_updates += updates;
  ++encoder_version_;  // every cached encoding is stale now
  beta_ = beta;
  enter_phase(caller_phase);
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

void Trainer::check_encoder_update(const EncoderUpdate& result) {
  encoder_update_checked_ = true;
  if (!std::isnan(result.mi_estimate))
    return;
  const std::string name = config_.find("encoder")->find("name")->text();
  if (auto_window_) {
    throw Error(fmt::format(
        "encoder '{}': encoder.auto_window grows the window while the I(C;Z) estimate stays "
        "under the Fano bound, but this encoder's update() reports no estimate "
        "(EncoderUpdate::mi_estimate is NaN): set auto_window: false, or report one "
        "(bcpo/encoder.hpp)",
        name));
  }
  const std::string message = fmt::format(
      "warning: encoder '{}' reports no I(C;Z) estimate (EncoderUpdate::mi_estimate is NaN): "
      "the window-sufficiency check against the Fano bound is off for this run, and "
      "mi_estimate is null in summary.json",
      name);
  // A resumed run checks again; the warning is recorded once.
  if (std::find(warnings_.begin(), warnings_.end(), message) != warnings_.end())
    return;
  warnings_.push_back(message);
  if (log_)
    log_(message);
}

void Trainer::pretrain_encoder(std::int64_t updates) {
  for (std::int64_t done = 0; done < updates;) {
    const int chunk = static_cast<int>(std::min<std::int64_t>(updates - done, 1000));
    update_encoder(chunk, options_.beta_start);
    done += chunk;
  }
}

void Trainer::check_sufficiency() {
  if (std::isnan(mi_estimate_))
    return;
  below_bound_ = mi_estimate_ < fano_bound_ ? below_bound_ + 1 : 0;
  if (below_bound_ < options_.window_patience)
    return;
  const bool grow = auto_window_ && window_ < max_window_;
  const std::string advice = grow           ? ": doubling k"
                             : auto_window_ ? " (k is at encoder.max_window)"
                                            : " (encoder.auto_window: true grows k)";
  if (!warned_window_) {
    const std::string message = fmt::format(
        "warning: step {}: the I(C;Z) estimate ({:.3f} nats) stayed below the Fano bound "
        "({:.3f} nats: {} context bins, delta {}) for {} episodes with a window of k = {}; "
        "the window may not carry enough information about the context{}",
        step_, mi_estimate_, fano_bound_, num_bins_, options_.fano_delta, below_bound_, window_,
        advice);
    warnings_.push_back(message);
    if (log_)
      log_(message);
    warned_window_ = true;
  }
  if (grow)
    grow_window();
}

void Trainer::grow_window() {
  ConfigNode& section = *config_.find("encoder");
  const int k = std::min(2 * window_, max_window_);
  section.set("window", ConfigNode::scalar(std::to_string(k), section.location()),
              section.location());
  const auto seed = static_cast<std::uint64_t>(*parse_integer(*config_.find("seed")));
  EncoderArgs args{obs_dim_, act_dim_, run_.context_space, seed, options_.threads};
  ConfigNode copy = section;
  run_.encoder = registry_->make_encoder(copy, args, "encoder");
  window_ = run_.encoder->window_length();
  policy_ = std::make_unique<ContextualPolicy>(run_.agent.get(), run_.encoder.get(),
                                               run_.context_space, obs_dim_, act_dim_);
  eval_policy_ = std::make_unique<ContextualPolicy>(run_.agent.get(), run_.encoder.get(),
                                                    run_.context_space, obs_dim_, act_dim_);
  ++encoder_version_;
  below_bound_ = 0;
  warned_window_ = false;
  if (best_policy_.step >= 0 && log_) {
    log_(
        fmt::format("step {}: the kept policy of step {} is dropped (its encoder had the smaller "
                    "window)",
                    step_, best_policy_.step));
  }
  best_policy_ = KeptPolicy{};
  // The run's config records the window its encoder now has (a resume rebuilds it so).
  write_file_atomically(dir_ / "config.yaml", to_yaml(config_));
  if (log_)
    log_(fmt::format("step {}: encoder rebuilt with a window of k = {}", step_, window_));
  pretrain_encoder(options_.encoder_pretrain_steps);
}

void Trainer::finish_episode() {
  run_.sampler->observe(context_, episode_return_);
  last_return_ = episode_return_;
  buffer_.end_episode();
  episode_open_ = false;
  ++episodes_;
  if (learning_ && trainable_encoder_ && options_.encoder_updates > 0) {
    const int updates = encoder_updates_after_episode();
    // An episode too short for an update leaves the estimate as it was: nothing to check.
    if (updates > 0) {
      update_encoder(updates, beta_at(step_));
      check_sufficiency();
    }
  }
  write_metrics_row();
}

int Trainer::encoder_updates_after_episode() {
  const std::int64_t period = options_.encoder_updates_per_steps;
  if (period == 0)
    return options_.encoder_updates;
  // The seed's episodes all last T steps, so N_enc per episode is N_enc per T steps; with early
  // termination (Hopper, Humanoid) short episodes would each get all N_enc. Integer credit keeps
  // the count exact over the run: floor(N_enc x (steps of the episodes so far) / T).
  encoder_update_credit_ += static_cast<std::int64_t>(options_.encoder_updates) * episode_length_;
  const std::int64_t updates = encoder_update_credit_ / period;
  encoder_update_credit_ -= updates * period;
  return static_cast<int>(updates);
}

void Trainer::write_metrics_row() {
  const double now =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double interval = now - last_row_time_;
  const double steps_per_second =
      interval > 0 ? static_cast<double>(step_ - last_row_step_) / interval : 0.0;
  last_row_time_ = now;
  last_row_step_ = step_;
  MetricsRow row;
  row.base = {std::to_string(step_), std::to_string(episodes_), format_double(episode_return_),
              std::to_string(episode_length_)};
  for (double v : context_.values)
    row.base.push_back(format_double(v));
  row.base.push_back(format_double(steps_per_second));
  row.base.push_back(std::to_string(summary_.updates));
  for (const auto& [name, value] : last_metrics_)
    row.agent.push_back(format_double(value));
  if (summary_.encoder_updates > 0) {
    row.encoder = {format_double(beta_),         std::to_string(window_),
                   format_double(encoder_loss_), format_double(encoder_rate_),
                   format_double(mi_estimate_),  format_double(fano_bound_)};
    for (double v : encoder_metrics_)
      row.encoder.push_back(format_double(v));
  }
  pending_rows_.push_back(std::move(row));
  flush_rows(false);
}

void Trainer::flush_rows(bool final) {
  // The header names the agent's and the encoder's metrics, known after their first updates;
  // rows wait until then (or until the end of a run too short to update).
  const bool encoder_columns =
      trainable_encoder_ && (options_.encoder_pretrain_steps > 0 || options_.encoder_updates > 0);
  if (!header_written_ && !final &&
      (metric_names_.empty() || (encoder_columns && summary_.encoder_updates == 0)))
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
    if (summary_.encoder_updates > 0) {
      out << ",beta,window,ib_loss,ib_kl,mi_estimate,fano_bound";
      for (const auto& name : encoder_metric_names_)
        out << ",encoder_" << name;
    }
    out << '\n';
    header_written_ = true;
    header_encoder_columns_ = summary_.encoder_updates > 0 ? 6 + encoder_metric_names_.size() : 0;
  }
  for (const auto& r : pending_rows_) {
    bool first = true;
    const auto cell = [&](const std::string& v) {
      out << (first ? "" : ",") << v;
      first = false;
    };
    for (const auto& v : r.base)
      cell(v);
    // Rows from before the first update have no metrics: pad them.
    for (std::size_t i = 0; i < metric_names_.size(); ++i)
      cell(i < r.agent.size() ? r.agent[i] : std::string());
    for (std::size_t i = 0; i < header_encoder_columns_; ++i)
      cell(i < r.encoder.size() ? r.encoder[i] : std::string());
    out << '\n';
  }
  pending_rows_.clear();
  if (!out)
    throw Error(path.string() + ": write failed");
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
  progress_ = std::move(report);
  progress_interval_ = interval_seconds;
}

std::string format_progress(const TrainProgress& p) {
  std::string line =
      fmt::format("step {}/{} ({:.0f}%): {:.0f} steps/s, {:.0f} updates/s", p.step, p.total_steps,
                  100.0 * p.step / p.total_steps, p.steps_per_second, p.updates_per_second);
  if (p.step < p.total_steps)
    line += ", ETA " + format_duration(p.eta_seconds);
  line += fmt::format(", {} episodes", p.episodes);
  if (std::isfinite(p.last_return))
    line += fmt::format(", return {:.1f}", p.last_return);
  if (std::isfinite(p.mi_estimate))
    line += fmt::format(", I(C;Z) {:.2f} / Fano {:.2f} nats", p.mi_estimate, p.fano_bound);
  return line;
}

void Trainer::report_progress(double now) {
  TrainProgress p;
  p.step = step_;
  p.total_steps = options_.total_steps;
  p.episodes = episodes_;
  p.elapsed_seconds = now;
  const double interval = now - last_log_time_;
  if (interval > 0) {
    p.steps_per_second = static_cast<double>(step_ - progress_step_) / interval;
    p.updates_per_second = static_cast<double>(summary_.updates - progress_updates_) / interval;
  }
  // ETA from the whole run's average rate: steadier than the last interval's.
  const double average = now > 0 ? static_cast<double>(step_) / now : 0.0;
  p.eta_seconds = average > 0 ? static_cast<double>(options_.total_steps - step_) / average : 0.0;
  p.last_return = last_return_;
  p.mi_estimate = mi_estimate_;
  p.fano_bound = fano_bound_;
  p.beta = beta_;
  last_log_time_ = now;
  progress_step_ = step_;
  progress_updates_ = summary_.updates;
  if (progress_)
    progress_(p);
  else if (log_)
    log_(format_progress(p));
}

TrainOptions validate_run(const ConfigNode& resolved, const RunComponents& run) {
  TrainOptions options = TrainOptions::from_config(resolved);
  const ConfigSection train(*resolved.find("train"), "train");
  const double memory = machine_memory_bytes();
  const auto refuse_over_memory = [&](const char* key, double bytes, const std::string& what) {
    if (bytes > memory) {
      train.fail(key, fmt::format("{} need {:.1f} GiB, more than this machine's memory "
                                  "({:.1f} GiB)",
                                  what, bytes / kGiB, memory / kGiB));
    }
  };
  check_eval_grid(run.context_space, options, train);
  const auto features = static_cast<double>(run.context_space.size());
  // An evaluation context per episode (a vector of the features' values) and its return.
  refuse_over_memory("eval_episodes",
                     static_cast<double>(options.eval_episodes) *
                         (sizeof(Context) + 8 * features + 32 + sizeof(double)),
                     fmt::format("{} evaluation episodes", options.eval_episodes));
  if (run.encoder && run.encoder->trainable() && run.encoder->window_length() > 0 && run.env) {
    // The encoder's minibatch of windows (with as many positives for InfoNCE) at the longest
    // window the run may reach: what the trainer itself allocates; the encoder's activations
    // come on top.
    int k = run.encoder->window_length();
    if (const ConfigNode* section = resolved.find("encoder")) {
      const ConfigNode* auto_window = section->find("auto_window");
      const ConfigNode* max_window = section->find("max_window");
      if (auto_window && auto_window->text() == "true" && max_window)
        k = std::max(k, static_cast<int>(parse_integer(*max_window).value_or(0)));
    }
    const EnvInfo& info = run.env->info();
    const double step_floats = 2.0 * static_cast<double>(info.observation_space.dim()) +
                               static_cast<double>(info.action_space.dim()) +
                               1;  // (s, a, s') and the mask
    const double copies = run.encoder->needs_positives() ? 2 : 1;
    refuse_over_memory(
        "encoder_batch_size",
        static_cast<double>(options.encoder_batch_size) * 4.0 * k * step_floats * copies,
        fmt::format("{} windows of up to {} steps per encoder update", options.encoder_batch_size,
                    k));
  }
  return options;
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
          options_.encoder_batch_size, window_);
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
    // Rows written after the checkpoint are replayed by this run: cut them off. A checkpoint
    // taken before the first row (the header waits for the first update's metrics) may find
    // no file, and there is nothing to cut.
    std::error_code ec;
    const fs::path metrics = dir_ / "metrics.csv";
    if (metrics_bytes_ > 0 || fs::exists(metrics, ec))
      fs::resize_file(metrics, metrics_bytes_, ec);
    if (ec)
      throw Error((dir_ / "metrics.csv").string() + ": cannot truncate: " + ec.message());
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
  checkpoint_every_ = options_.checkpoint_every;
  if (checkpoint_every_ > 0 && !resumed_)
    next_checkpoint_ = checkpoint_every_;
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
    const double now =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (options_.eval_every > 0 && step_ % options_.eval_every == 0 &&
        step_ < options_.total_steps) {
      enter_phase(Phase::evaluation);
      summary_.evaluations.push_back(evaluate());
      consider_for_final_policy(summary_.evaluations.back());
      if (log_) {
        log_(fmt::format("step {}/{}: evaluation return {:.1f}", step_, options_.total_steps,
                         summary_.evaluations.back().mean()));
      }
    }
    if (options_.snapshot_every > 0 && step_ % options_.snapshot_every == 0) {
      enter_phase(Phase::saving);
      // The state of this step (at the last step, the last policy, whatever final_policy keeps).
      save_model_folder(snapshot_folder(dir_, step_), config_, *run_.agent, run_.encoder.get());
    }
    const double interval = progress_ ? progress_interval_ : options_.log_every_seconds;
    if ((progress_ || log_) && now - last_log_time_ >= interval)
      report_progress(now);
    if (!episode_open_) {
      enter_phase(Phase::saving);
      if (stop_ != nullptr && stop_->load() != 0) {
        write_checkpoint();
        summary_.interrupted = true;
        summary_.total_steps = step_;
        summary_.episodes = episodes_;
        if (log_) {
          log_(
              fmt::format("interrupted at step {}: checkpoint written to {}; continue with "
                          "`bcpo train --resume {}`",
                          step_, checkpoint_path(dir_).string(), dir_.string()));
        }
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
  flush_rows(true);
  if (progress_) {
    report_progress(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
  }
  enter_phase(Phase::evaluation);
  summary_.evaluations.push_back(evaluate());
  const std::optional<KeptPolicy> last_policy = settle_final_policy();
  summary_.in_dist_return = std::numeric_limits<double>::quiet_NaN();
  summary_.ood_return = std::numeric_limits<double>::quiet_NaN();
  enter_phase(Phase::grid_evaluation);
  if (options_.eval_grid_episodes > 0) {
    const auto seed = static_cast<std::uint64_t>(*parse_integer(*config_.find("seed")));
    const GridSummary grid =
        evaluate_grid(*run_.eval_env, *run_.agent, run_.encoder.get(), run_.context_space,
                      make_context_grid(run_.context_space, options_.eval_grid),
                      options_.eval_grid_episodes, seed);
    summary_.grid = grid;
    summary_.in_dist_return = grid.in_dist_return;
    summary_.ood_return = grid.ood_return;
    const std::string& backend = run_.eval_env->info().backend;
    write_eval_csv(dir_ / "eval.csv", run_.context_space, grid, backend);
    record_eval_summary(dir_ / "eval_summary.json", backend, options_.eval_grid, grid,
                        options_.eval_grid_episodes, seed);
  }
  summary_.total_steps = step_;
  summary_.episodes = episodes_;
  summary_.encoder_window = window_;
  summary_.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  enter_phase(Phase::saving);
  save_run_model(dir_, config_, *run_.agent, run_.encoder.get());
  if (last_policy)  // the checkpoint trains on from the last state
    load_policy(*last_policy, "the last policy");
  write_checkpoint();          // a finished run can be extended: --resume with a larger total_steps
  enter_phase(Phase::saving);  // the time of the saves above, into phase_seconds
  write_summary();
  if (log_) {
    log_(fmt::format("done: {} steps in {:.1f} s; final evaluation return {:.1f} over {} episodes",
                     step_, summary_.wall_seconds, summary_.final_evaluation.mean(),
                     summary_.final_evaluation.returns.size()));
  }
  return summary_;
}

void Trainer::maybe_checkpoint() {
  if (checkpoint_every_ <= 0 || step_ < next_checkpoint_ || step_ >= options_.total_steps)
    return;
  write_checkpoint();
  while (next_checkpoint_ <= step_)
    next_checkpoint_ += checkpoint_every_;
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
  json << "  \"mi_estimate\": " << json_number(mi_estimate_, 10) << ",\n";
  json << "  \"fano_bound\": " << json_number(fano_bound_, 10) << ",\n";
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
