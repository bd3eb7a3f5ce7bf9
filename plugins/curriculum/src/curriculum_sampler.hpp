#pragma once
// The `curriculum` context sampler (BCPO seed, section 7): the train range of every feature with
// positive width is cut into N_bin(t) equal bins, N_bin growing from bins_initial to bins_final
// by one every grow_every observed episodes. A grid cell (one bin per feature) is drawn by a
// softmax over the cells' average returns, normalized by the spread of those returns, so the
// cells where the agent does well (the easy ones) come first; within a cell the context is
// uniform. A categorical feature (the mixture's engine) is not binned: it is drawn with its
// category weights, independently of the cell. See README.md for the details.
#include <cstdint>
#include <optional>
#include <vector>

#include "bcpo/config.hpp"
#include "bcpo/context_sampler.hpp"

namespace bcpo::plugins {

struct CurriculumOptions {
  int bins_initial = 2;
  int bins_final = 8;
  int grow_every = 50;
  double temperature = 1.0;
};

ConfigSchema curriculum_schema();
// Reads a validated section; cross-checks (bins_final >= bins_initial, the grid size) are
// ConfigErrors naming the key with its file and line.
CurriculumOptions curriculum_options(const ConfigSection& cfg, const ContextSpace& space);

class CurriculumSampler final : public ContextSampler {
 public:
  // Grid cells larger than this are refused (bins_final ^ active features).
  static constexpr std::size_t kMaxCells = std::size_t{1} << 20;
  // The average return of a cell is the cumulative mean of its first kMemory returns, then an
  // exponential moving average with weight 1 / kMemory on each new return.
  static constexpr double kMemory = 20.0;

  CurriculumSampler(ContextSpace space, CurriculumOptions options);

  Context sample(Rng& rng) override;
  void observe(const Context& context, double episode_return) override;
  double probability(const Context& context) const override;
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

  int bins() const { return bins_; }
  std::int64_t episodes() const { return episodes_; }
  std::size_t num_cells() const { return probs_.size(); }
  // The indices of the features with positive train width, the grid's axes.
  const std::vector<std::size_t>& active_features() const { return active_; }
  // The cell of a context (nullopt outside the train range); ContextError on a wrong size.
  std::optional<std::size_t> cell_of(const Context& context) const;
  // The current probability of each cell.
  const std::vector<double>& cell_probabilities() const { return probs_; }
  // The center of a cell (fixed features at their value).
  Context cell_center(std::size_t cell) const;

 private:
  void check_size(const Context& context) const;
  std::size_t bin_of(std::size_t feature, double value) const;
  void grow_to(int bins);
  void update_probabilities();

  ContextSpace space_;
  CurriculumOptions options_;
  std::vector<std::size_t> active_;
  std::vector<std::size_t> categorical_;  // drawn by their weights, outside the cells
  int bins_ = 1;
  std::int64_t episodes_ = 0;
  std::vector<double> mean_;   // per cell: average return
  std::vector<double> count_;  // per cell: returns observed (1 for a value inherited on growth)
  std::vector<double> probs_;  // per cell: sampling probability
  double cell_volume_ = 1.0;   // product of width / bins over the active features
};

}  // namespace bcpo::plugins
