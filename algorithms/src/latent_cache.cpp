#include "bcpo/latent_cache.hpp"

#include <algorithm>
#include <cmath>

#include "checkpoint_io.hpp"

namespace bcpo {

LatentCache::LatentCache(int observation_dim, int action_dim, int latent_dim)
    : observation_dim_(observation_dim), action_dim_(action_dim), latent_dim_(latent_dim) {}

void LatentCache::add_episode(std::int64_t id) {
  if (entries_.empty())
    first_id_ = id;
  entries_.emplace_back();
}

void LatentCache::fill(const ReplaySample& sample, const ReplayBuffer& buffer, Encoder& encoder,
                       int window, int window_start, std::int64_t version,
                       const ContextSpace& space, bool sample_latent, Rng& rng,
                       Eigen::MatrixXf& latents) {
  const auto batch = static_cast<int>(sample.episode_ids.size());
  const std::int64_t oldest = buffer.episode_id(0);
  while (!entries_.empty() && first_id_ < oldest) {
    entries_.pop_front();
    ++first_id_;
  }
  stale_ids_.clear();
  for (int b = 0; b < batch; ++b) {
    const std::int64_t id = sample.episode_ids[b];
    Entry& e = entry(id);
    const int want = std::clamp(buffer.length_of(id) - window_start, 0, window);
    if (e.version != version || e.steps != want) {
      e.version = version;
      e.steps = want;  // marks it pending, so a repeated id is encoded once
      stale_ids_.push_back(id);
    }
  }
  if (!stale_ids_.empty()) {
    const auto n = static_cast<Eigen::Index>(stale_ids_.size());
    stale_windows_.steps.resize(
        static_cast<Eigen::Index>(window) * (2 * observation_dim_ + action_dim_), n);
    stale_windows_.mask.resize(window, n);
    stale_contexts_.resize(static_cast<Eigen::Index>(space.size()), n);
    for (Eigen::Index j = 0; j < n; ++j) {
      buffer.fill_window(stale_ids_[j], window, window, stale_windows_, j, window_start);
      space.normalize_into(buffer.context_of(stale_ids_[j]), stale_contexts_.col(j).data());
    }
    encoder.encode(stale_windows_, stale_contexts_, stale_mean_, stale_log_std_);
    for (Eigen::Index j = 0; j < n; ++j) {
      Entry& e = entry(stale_ids_[j]);
      e.mean = stale_mean_.col(j);
      e.log_std = stale_log_std_.col(j);
    }
  }
  latents.resize(latent_dim_, batch);
  for (int b = 0; b < batch; ++b) {
    const Entry& e = entry(sample.episode_ids[b]);
    auto z = latents.col(b);
    z = e.mean;
    if (sample_latent) {
      // Fresh noise per batch: the same distribution as re-encoding and sampling each batch.
      for (int d = 0; d < latent_dim_; ++d)
        z[d] += std::exp(e.log_std[d]) * static_cast<float>(rng.normal());
    }
  }
}

void LatentCache::save(nn::ArchiveWriter& out) const {
  using checkpoint_io::column;
  out.add_integer("cache.first_id", first_id_);
  std::vector<double> versions, steps;
  nn::Matrix<float> means(latent_dim_, static_cast<Eigen::Index>(entries_.size()));
  nn::Matrix<float> log_stds(latent_dim_, static_cast<Eigen::Index>(entries_.size()));
  means.setZero();
  log_stds.setZero();
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    versions.push_back(static_cast<double>(entries_[i].version));
    steps.push_back(entries_[i].steps);
    if (entries_[i].mean.size() == latent_dim_) {
      means.col(static_cast<Eigen::Index>(i)) = entries_[i].mean;
      log_stds.col(static_cast<Eigen::Index>(i)) = entries_[i].log_std;
    }
  }
  out.add("cache.versions", column(versions));
  out.add("cache.steps", column(steps));
  out.add("cache.means", means);
  out.add("cache.log_stds", log_stds);
}

void LatentCache::load(const nn::ArchiveReader& in) {
  using checkpoint_io::read_column;
  const std::vector<double> versions = read_column(in, "cache.versions");
  const std::vector<double> steps = read_column(in, "cache.steps");
  nn::Matrix<float> means(latent_dim_, static_cast<Eigen::Index>(versions.size()));
  nn::Matrix<float> log_stds(latent_dim_, static_cast<Eigen::Index>(versions.size()));
  in.get("cache.means", means);
  in.get("cache.log_stds", log_stds);
  std::deque<Entry> entries;
  for (std::size_t i = 0; i < versions.size(); ++i) {
    Entry e;
    e.version = static_cast<std::int64_t>(versions[i]);
    e.steps = static_cast<int>(steps[i]);
    if (e.version >= 0) {
      e.mean = means.col(static_cast<Eigen::Index>(i));
      e.log_std = log_stds.col(static_cast<Eigen::Index>(i));
    }
    entries.push_back(std::move(e));
  }
  first_id_ = in.integer("cache.first_id");
  entries_ = std::move(entries);
}

}  // namespace bcpo
