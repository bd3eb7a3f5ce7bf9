#include "bcpo/replay.hpp"

#include <algorithm>
#include <cmath>

#include "bcpo/error.hpp"

namespace bcpo {

ReplayBuffer::ReplayBuffer(int observation_dim, int action_dim, std::int64_t capacity)
    : observation_dim_(observation_dim), action_dim_(action_dim), capacity_(capacity) {
  if (observation_dim < 1 || action_dim < 1) {
    throw Error("replay buffer: observation and action sizes must be positive");
  }
  if (capacity < 1)
    throw Error("replay buffer: capacity must be >= 1, got " + std::to_string(capacity));
}

std::int64_t ReplayBuffer::begin_episode(const Context& context, double sampler_probability) {
  if (!episodes_.empty() && !episodes_.back().complete) {
    throw Error("replay buffer: begin_episode while episode " +
                std::to_string(episodes_.back().id) + " is still being collected");
  }
  Episode e;
  e.id = next_id_++;
  e.first = next_index_;
  e.context = context;
  e.sampler_probability = sampler_probability;
  e.observations.resize(observation_dim_, 0);
  e.actions.resize(action_dim_, 0);
  e.next_observations.resize(observation_dim_, 0);
  firsts_.push_back(e.first);
  episodes_.push_back(std::move(e));
  return episodes_.back().id;
}

void ReplayBuffer::evict_for_one() {
  std::size_t evicted = 0;
  while (stored_ >= capacity_ && episodes_.size() > 1) {
    stored_ -= episodes_.front().length;
    episodes_.pop_front();
    ++evicted;
  }
  firsts_.erase(firsts_.begin(), firsts_.begin() + static_cast<std::ptrdiff_t>(evicted));
  if (stored_ >= capacity_) {
    throw Error("replay buffer: one episode exceeds the capacity of " + std::to_string(capacity_) +
                " transitions");
  }
}

void ReplayBuffer::add(std::span<const float> observation, std::span<const float> action,
                       double reward, std::span<const float> next_observation, bool terminated) {
  if (episodes_.empty() || episodes_.back().complete) {
    throw Error("replay buffer: add() outside an episode (call begin_episode first)");
  }
  if (observation.size() != static_cast<std::size_t>(observation_dim_) ||
      next_observation.size() != static_cast<std::size_t>(observation_dim_) ||
      action.size() != static_cast<std::size_t>(action_dim_)) {
    throw Error("replay buffer: a transition of observation size " +
                std::to_string(observation.size()) + " (next " +
                std::to_string(next_observation.size()) + ") and action size " +
                std::to_string(action.size()) + "; the buffer holds observations of " +
                std::to_string(observation_dim_) + " and actions of " +
                std::to_string(action_dim_) + " (the env's spaces changed within a run?)");
  }
  evict_for_one();
  Episode& e = episodes_.back();
  // Columns grow geometrically so that a long episode costs amortised O(1) per step.
  if (e.length == e.observations.cols()) {
    const Eigen::Index grown = std::max<Eigen::Index>(16, 2 * e.observations.cols());
    e.observations.conservativeResize(Eigen::NoChange, grown);
    e.actions.conservativeResize(Eigen::NoChange, grown);
    e.next_observations.conservativeResize(Eigen::NoChange, grown);
  }
  const Eigen::Index t = e.length;
  e.observations.col(t) = Eigen::Map<const Eigen::VectorXf>(observation.data(), observation_dim_);
  e.actions.col(t) = Eigen::Map<const Eigen::VectorXf>(action.data(), action_dim_);
  e.next_observations.col(t) =
      Eigen::Map<const Eigen::VectorXf>(next_observation.data(), observation_dim_);
  e.rewards.push_back(static_cast<float>(reward));
  e.terminated.push_back(terminated ? 1 : 0);
  ++e.length;
  ++stored_;
  ++next_index_;
}

void ReplayBuffer::end_episode() {
  if (episodes_.empty() || episodes_.back().complete) {
    throw Error("replay buffer: end_episode() without an episode being collected");
  }
  Episode& e = episodes_.back();
  e.complete = true;
  e.observations.conservativeResize(Eigen::NoChange, e.length);
  e.actions.conservativeResize(Eigen::NoChange, e.length);
  e.next_observations.conservativeResize(Eigen::NoChange, e.length);
  if (e.length == 0) {
    episodes_.pop_back();  // nothing to keep
    firsts_.pop_back();
  }
}

namespace {
// The position of the last of `firsts` (ascending) at or before `index` (which is at or after
// firsts[0]), as std::upper_bound - 1 finds it, but without branches (a conditional move per
// halving): upper_bound's branches go either way at random here, and their mispredictions were
// most of sample()'s time once its cache misses overlapped.
std::size_t last_at_or_before(const std::vector<std::int64_t>& firsts, std::int64_t index) {
  const std::int64_t* base = firsts.data();
  std::size_t count = firsts.size();
  while (count > 1) {
    const std::size_t half = count / 2;
    base = base[half] <= index ? base + half : base;
    count -= half;
  }
  return static_cast<std::size_t>(base - firsts.data());
}
}  // namespace

void ReplayBuffer::sample(int batch_size, Rng& rng, ReplaySample& out) const {
  if (batch_size < 1)
    throw Error("replay buffer: batch size must be >= 1");
  if (stored_ < batch_size) {
    throw Error("replay buffer: a batch of " + std::to_string(batch_size) + " needs at least as " +
                "many transitions, the buffer holds " + std::to_string(stored_));
  }
  TransitionBatch& b = out.batch;
  b.observations.resize(observation_dim_, batch_size);
  b.actions.resize(action_dim_, batch_size);
  b.rewards.resize(batch_size);
  b.next_observations.resize(observation_dim_, batch_size);
  b.terminated.resize(batch_size);
  out.episode_ids.resize(batch_size);
  out.steps.resize(batch_size);
  // Three passes: the first draws every transition (the same draws in the same order) and asks
  // for its episode's record, the second for the transition's cache lines, the third copies;
  // episodes' records and columns lie all over the heap, and copying each transition right after
  // finding it waited on one cache miss after another.
  const std::int64_t oldest = firsts_.front();
  for (int i = 0; i < batch_size; ++i) {
    const std::int64_t index = oldest + static_cast<std::int64_t>(rng.below(stored_));
    const std::size_t position = last_at_or_before(firsts_, index);
    const auto* record = reinterpret_cast<const char*>(&episodes_[position]);
    for (std::size_t line = 0; line < sizeof(Episode); line += 64)
      __builtin_prefetch(record + line);
    out.episode_ids[i] = static_cast<std::int64_t>(position);  // its id replaces it below
    out.steps[i] = static_cast<int>(index - firsts_[position]);
  }
  for (int i = 0; i < batch_size; ++i) {
    const Episode& e = episodes_[static_cast<std::size_t>(out.episode_ids[i])];
    const Eigen::Index t = out.steps[i];
    __builtin_prefetch(e.observations.col(t).data());
    __builtin_prefetch(e.actions.col(t).data());
    __builtin_prefetch(e.next_observations.col(t).data());
    __builtin_prefetch(e.rewards.data() + t);
    __builtin_prefetch(e.terminated.data() + t);
  }
  for (int i = 0; i < batch_size; ++i) {
    const Episode& e = episodes_[static_cast<std::size_t>(out.episode_ids[i])];
    const Eigen::Index t = out.steps[i];
    // Eigen's column copies, inline (std::copy_n called memmove for each; the sampling took as
    // long either way in a profile of a small Pendulum run: 3.3% against 3.7% of the run).
    b.observations.col(i) = e.observations.col(t);
    b.actions.col(i) = e.actions.col(t);
    b.rewards[i] = e.rewards[t];
    b.next_observations.col(i) = e.next_observations.col(t);
    b.terminated[i] = e.terminated[t];
    out.episode_ids[i] = e.id;
  }
}

const ReplayBuffer::Episode& ReplayBuffer::find(std::int64_t id) const {
  return episodes_[index_of(id)];
}

std::size_t ReplayBuffer::index_of(std::int64_t episode_id) const {
  // Ids are consecutive within the deque.
  if (!episodes_.empty()) {
    const std::int64_t offset = episode_id - episodes_.front().id;
    if (offset >= 0 && offset < static_cast<std::int64_t>(episodes_.size()) &&
        episodes_[offset].id == episode_id) {
      return static_cast<std::size_t>(offset);
    }
    for (std::size_t i = 0; i < episodes_.size(); ++i) {
      if (episodes_[i].id == episode_id)
        return i;
    }
  }
  throw Error("replay buffer: episode " + std::to_string(episode_id) + " is not stored");
}

ReplayBuffer::EpisodeInfo ReplayBuffer::episode(std::size_t index) const {
  const Episode& e = episodes_.at(index);
  return {e.id, e.length, e.complete, e.context, e.sampler_probability};
}

void ReplayBuffer::fill_window(std::int64_t episode_id, int k, int steps, WindowBatch& out,
                               Eigen::Index column, int first) const {
  const Episode& e = find(episode_id);
  if (first < 0) {
    throw Error("replay buffer: window of episode " + std::to_string(episode_id) +
                " starts at step " + std::to_string(first));
  }
  const int step_size = 2 * observation_dim_ + action_dim_;
  const int present = std::max(0, std::min({k, steps, e.length - first}));
  auto col = out.steps.col(column);
  for (int t = 0; t < present; ++t) {
    col.segment(t * step_size, observation_dim_) = e.observations.col(first + t);
    col.segment(t * step_size + observation_dim_, action_dim_) = e.actions.col(first + t);
    col.segment(t * step_size + observation_dim_ + action_dim_, observation_dim_) =
        e.next_observations.col(first + t);
    out.mask(t, column) = 1.0f;
  }
  for (int t = present; t < k; ++t) {
    col.segment(t * step_size, step_size).setZero();
    out.mask(t, column) = 0.0f;
  }
}

void ReplayBuffer::fill_transition(std::int64_t episode_id, int step, Eigen::MatrixXf& observations,
                                   Eigen::MatrixXf& actions, Eigen::MatrixXf& next_observations,
                                   Eigen::Index column) const {
  const Episode& e = find(episode_id);
  if (step < 0 || step >= e.length) {
    throw Error("replay buffer: episode " + std::to_string(episode_id) + " has no step " +
                std::to_string(step));
  }
  observations.col(column) = e.observations.col(step);
  actions.col(column) = e.actions.col(step);
  next_observations.col(column) = e.next_observations.col(step);
}

void ReplayBuffer::save(nn::ArchiveWriter& out, const std::string& prefix) const {
  out.add_integer(prefix + ".observation_dim", observation_dim_);
  out.add_integer(prefix + ".action_dim", action_dim_);
  out.add_integer(prefix + ".capacity", capacity_);
  out.add_integer(prefix + ".next_index", next_index_);
  out.add_integer(prefix + ".next_id", next_id_);
  out.add_integer(prefix + ".episodes", static_cast<std::int64_t>(episodes_.size()));
  for (std::size_t i = 0; i < episodes_.size(); ++i) {
    const Episode& e = episodes_[i];
    const std::string p = prefix + ".episode" + std::to_string(i);
    out.add_integer(p + ".id", e.id);
    out.add_integer(p + ".first", e.first);
    out.add_integer(p + ".complete", e.complete ? 1 : 0);
    out.add_number(p + ".probability", e.sampler_probability);
    out.add(p + ".context",
            Eigen::MatrixXd(Eigen::Map<const Eigen::VectorXd>(
                e.context.values.data(), static_cast<Eigen::Index>(e.context.values.size()))));
    out.add(p + ".observations", Eigen::MatrixXf(e.observations.leftCols(e.length)));
    out.add(p + ".actions", Eigen::MatrixXf(e.actions.leftCols(e.length)));
    out.add(p + ".next_observations", Eigen::MatrixXf(e.next_observations.leftCols(e.length)));
    Eigen::MatrixXf rt(2, e.length);
    for (int t = 0; t < e.length; ++t) {
      rt(0, t) = e.rewards[t];
      rt(1, t) = e.terminated[t];
    }
    out.add(p + ".rewards_terminated", rt);
  }
}

void ReplayBuffer::load(const nn::ArchiveReader& in, const std::string& prefix) {
  if (in.integer(prefix + ".observation_dim") != observation_dim_ ||
      in.integer(prefix + ".action_dim") != action_dim_) {
    throw Error(in.source() + ": the replay buffer holds transitions of another environment (" +
                std::to_string(in.integer(prefix + ".observation_dim")) + "/" +
                std::to_string(in.integer(prefix + ".action_dim")) +
                " observation/action sizes, expected " + std::to_string(observation_dim_) + "/" +
                std::to_string(action_dim_) + ")");
  }
  std::deque<Episode> episodes;
  std::int64_t stored = 0;
  const std::int64_t count = in.integer(prefix + ".episodes");
  for (std::int64_t i = 0; i < count; ++i) {
    const std::string p = prefix + ".episode" + std::to_string(i);
    Episode e;
    e.id = in.integer(p + ".id");
    e.first = in.integer(p + ".first");
    e.complete = in.integer(p + ".complete") != 0;
    e.sampler_probability = in.number(p + ".probability");
    Eigen::MatrixXd context(in.shape(p + ".context").first, 1);
    in.get(p + ".context", context);
    e.context.values.assign(context.data(), context.data() + context.size());
    const Eigen::Index length = in.shape(p + ".rewards_terminated").second;
    if (length > capacity_) {
      throw Error(in.source() + ": replay episode " + std::to_string(i) +
                  " is longer than the capacity");
    }
    e.length = static_cast<int>(length);
    e.observations.resize(observation_dim_, length);
    e.actions.resize(action_dim_, length);
    e.next_observations.resize(observation_dim_, length);
    in.get(p + ".observations", e.observations);
    in.get(p + ".actions", e.actions);
    in.get(p + ".next_observations", e.next_observations);
    Eigen::MatrixXf rt(2, length);
    in.get(p + ".rewards_terminated", rt);
    for (Eigen::Index t = 0; t < length; ++t) {
      e.rewards.push_back(rt(0, t));
      e.terminated.push_back(rt(1, t) != 0.0f ? 1 : 0);
    }
    stored += length;
    episodes.push_back(std::move(e));
  }
  episodes_ = std::move(episodes);
  firsts_.clear();
  for (const Episode& e : episodes_)
    firsts_.push_back(e.first);
  stored_ = stored;
  next_index_ = in.integer(prefix + ".next_index");
  next_id_ = in.integer(prefix + ".next_id");
}

}  // namespace bcpo
