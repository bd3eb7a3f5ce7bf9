#include "curriculum_sampler.hpp"

#include <algorithm>
#include <cmath>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::plugins {

namespace {

constexpr const char* kStateTag = "bcpo-curriculum-sampler-v1";

std::size_t cells_for(int bins, std::size_t dims) {
  std::size_t n = 1;
  for (std::size_t i = 0; i < dims; ++i)
    n *= static_cast<std::size_t>(bins);
  return n;
}

// bins ^ dims, or kMaxCells + 1 when it would exceed kMaxCells.
std::size_t capped_cells(std::int64_t bins, std::size_t dims) {
  std::size_t n = 1;
  for (std::size_t i = 0; i < dims; ++i) {
    if (n > CurriculumSampler::kMaxCells / static_cast<std::size_t>(bins))
      return CurriculumSampler::kMaxCells + 1;
    n *= static_cast<std::size_t>(bins);
  }
  return n;
}

[[noreturn]] void bad_state(const std::string& why) {
  throw Error("curriculum sampler: cannot load the saved state: " + why);
}

}  // namespace

ConfigSchema curriculum_schema() {
  ConfigSchema schema;
  schema.integer("bins_initial", 2, "bins per context feature at the start of training")
      .at_least(1);
  schema.integer("bins_final", 8, "bins per context feature once fully grown (>= bins_initial)")
      .at_least(1);
  schema.integer("grow_every", 50, "observed episodes between two growths of the bin count")
      .at_least(1);
  schema.number("temperature", 1.0, "softmax temperature over the normalized average returns")
      .greater_than(0);
  return schema;
}

CurriculumOptions curriculum_options(const ConfigSection& cfg, const ContextSpace& space) {
  CurriculumOptions o;
  const std::int64_t initial = cfg.integer("bins_initial");
  const std::int64_t final_bins = cfg.integer("bins_final");
  const std::int64_t every = cfg.integer("grow_every");
  constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();
  if (initial > kIntMax)
    cfg.fail("bins_initial", "must be at most " + std::to_string(kIntMax));
  if (final_bins < initial) {
    cfg.fail("bins_final", "must be >= bins_initial (" + std::to_string(initial) + "), got " +
                               std::to_string(final_bins));
  }
  if (final_bins > kIntMax)
    cfg.fail("bins_final", "must be at most " + std::to_string(kIntMax));
  if (every > kIntMax)
    cfg.fail("grow_every", "must be at most " + std::to_string(kIntMax));
  std::size_t dims = 0;
  for (const auto& f : space.features())
    dims += f.train.width() > 0 && !f.categorical() ? 1 : 0;
  if (capped_cells(final_bins, dims) > CurriculumSampler::kMaxCells) {
    cfg.fail("bins_final", std::to_string(final_bins) + " bins over " + std::to_string(dims) +
                               " varying context features make more than " +
                               std::to_string(CurriculumSampler::kMaxCells) + " grid cells");
  }
  o.bins_initial = static_cast<int>(initial);
  o.bins_final = static_cast<int>(final_bins);
  o.grow_every = static_cast<int>(every);
  o.temperature = cfg.number("temperature");
  return o;
}

CurriculumSampler::CurriculumSampler(ContextSpace space, CurriculumOptions options)
    : space_(std::move(space)), options_(options) {
  if (options_.bins_initial < 1 || options_.bins_final < options_.bins_initial ||
      options_.grow_every < 1 || !(options_.temperature > 0)) {
    throw Error("curriculum sampler: invalid options");
  }
  for (std::size_t i = 0; i < space_.size(); ++i) {
    if (space_[i].categorical())
      categorical_.push_back(i);
    else if (space_[i].train.width() > 0)
      active_.push_back(i);
  }
  if (capped_cells(options_.bins_final, active_.size()) > kMaxCells)
    throw Error("curriculum sampler: too many grid cells");
  bins_ = options_.bins_initial;
  const std::size_t n = cells_for(bins_, active_.size());
  mean_.assign(n, 0.0);
  count_.assign(n, 0.0);
  update_probabilities();
}

void CurriculumSampler::check_size(const Context& context) const {
  if (context.values.size() != space_.size()) {
    throw ContextError("curriculum sampler: context has " + std::to_string(context.values.size()) +
                       " values, expected " + std::to_string(space_.size()));
  }
}

std::size_t CurriculumSampler::bin_of(std::size_t feature, double value) const {
  const Range& r = space_[feature].train;
  const double frac = (value - r.low) / r.width();
  const auto b = static_cast<std::int64_t>(std::floor(frac * bins_));
  return static_cast<std::size_t>(std::clamp<std::int64_t>(b, 0, bins_ - 1));
}

std::optional<std::size_t> CurriculumSampler::cell_of(const Context& context) const {
  check_size(context);
  for (std::size_t i = 0; i < space_.size(); ++i) {
    if (!space_[i].train.contains(context.values[i]))
      return std::nullopt;
  }
  std::size_t cell = 0, stride = 1;
  for (const std::size_t f : active_) {
    cell += stride * bin_of(f, context.values[f]);
    stride *= static_cast<std::size_t>(bins_);
  }
  return cell;
}

Context CurriculumSampler::cell_center(std::size_t cell) const {
  Context c;
  c.values.reserve(space_.size());
  for (const auto& f : space_.features())
    c.values.push_back(f.train.low);
  for (const std::size_t f : active_) {
    const std::size_t b = cell % static_cast<std::size_t>(bins_);
    cell /= static_cast<std::size_t>(bins_);
    const Range& r = space_[f].train;
    c.values[f] = r.low + (static_cast<double>(b) + 0.5) * r.width() / bins_;
  }
  return c;
}

Context CurriculumSampler::sample(Rng& rng) {
  // The cell: inverse CDF of the softmax probabilities.
  const double u = rng.uniform();
  std::size_t cell = probs_.size() - 1;
  double acc = 0.0;
  for (std::size_t i = 0; i < probs_.size(); ++i) {
    acc += probs_[i];
    if (u < acc) {
      cell = i;
      break;
    }
  }
  while (cell > 0 && probs_[cell] <= 0.0)  // rounding past the end: the last cell with mass
    --cell;
  // Within the cell: uniform.
  Context c;
  c.values.reserve(space_.size());
  for (const auto& f : space_.features())
    c.values.push_back(f.train.low);
  for (const std::size_t f : active_) {
    const std::size_t b = cell % static_cast<std::size_t>(bins_);
    cell /= static_cast<std::size_t>(bins_);
    const Range& r = space_[f].train;
    const double v = r.low + (static_cast<double>(b) + rng.uniform()) * r.width() / bins_;
    c.values[f] = std::clamp(v, r.low, r.high);
  }
  for (const std::size_t f : categorical_)
    c.values[f] = draw_category(space_[f], rng);
  return c;
}

void CurriculumSampler::observe(const Context& context, double episode_return) {
  const std::optional<std::size_t> cell = cell_of(context);
  ++episodes_;
  // A context outside the train range or a non-finite return updates no statistics; the
  // episode still counts towards the growth schedule.
  if (cell && std::isfinite(episode_return)) {
    double& n = count_[*cell];
    n += 1.0;
    mean_[*cell] += (episode_return - mean_[*cell]) / std::min(n, kMemory);
  }
  const std::int64_t grown = options_.bins_initial + episodes_ / options_.grow_every;
  const int target = static_cast<int>(std::min<std::int64_t>(grown, options_.bins_final));
  if (target > bins_)
    grow_to(target);
  update_probabilities();
}

// Each new cell inherits the average return of the old cell holding its center, weighted as one
// observation (so it keeps its place in the ordering but adapts quickly); cells of never-visited
// old cells stay unvisited.
void CurriculumSampler::grow_to(int bins) {
  const int old_bins = bins_;
  const std::vector<double> old_mean = std::move(mean_);
  const std::vector<double> old_count = std::move(count_);
  const std::size_t n = cells_for(bins, active_.size());
  mean_.assign(n, 0.0);
  count_.assign(n, 0.0);
  for (std::size_t cell = 0; cell < n; ++cell) {
    std::size_t rest = cell, old_cell = 0, old_stride = 1;
    for (std::size_t k = 0; k < active_.size(); ++k) {
      const std::size_t b = rest % static_cast<std::size_t>(bins);
      rest /= static_cast<std::size_t>(bins);
      const double center = (static_cast<double>(b) + 0.5) / bins;
      const auto ob = std::min<std::size_t>(static_cast<std::size_t>(center * old_bins),
                                            static_cast<std::size_t>(old_bins - 1));
      old_cell += old_stride * ob;
      old_stride *= static_cast<std::size_t>(old_bins);
    }
    mean_[cell] = old_mean[old_cell];
    count_[cell] = std::min(old_count[old_cell], 1.0);
  }
  bins_ = bins;
}

// Softmax over (mean - best) / (spread * temperature), spread = best - worst average return of
// the visited cells. Unvisited cells get the best average (optimism: each is tried early). With
// no visited cell, or all equal, the cells are equally likely.
void CurriculumSampler::update_probabilities() {
  const std::size_t n = mean_.size();
  cell_volume_ = 1.0;
  for (const std::size_t f : active_)
    cell_volume_ *= space_[f].train.width() / bins_;
  double hi = -std::numeric_limits<double>::infinity();
  double lo = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    if (count_[i] > 0) {
      hi = std::max(hi, mean_[i]);
      lo = std::min(lo, mean_[i]);
    }
  }
  probs_.assign(n, 1.0 / static_cast<double>(n));
  const double spread = hi - lo;
  if (!(spread > 0) || !std::isfinite(spread))
    return;
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double value = count_[i] > 0 ? mean_[i] : hi;
    probs_[i] = std::exp((value - hi) / (spread * options_.temperature));
    total += probs_[i];
  }
  for (double& p : probs_)
    p /= total;
}

double CurriculumSampler::probability(const Context& context) const {
  const std::optional<std::size_t> cell = cell_of(context);
  if (!cell)
    return 0.0;
  double p = probs_[*cell] / cell_volume_;
  for (const std::size_t f : categorical_)
    p *= space_[f].category_probability(context.values[f]);
  return p;
}

void CurriculumSampler::save(std::ostream& out) const {
  std::ostringstream s;
  s.precision(17);
  s << kStateTag << '\n'
    << "features " << active_.size() << '\n'
    << "episodes " << episodes_ << " bins " << bins_ << " cells " << mean_.size() << '\n';
  for (std::size_t i = 0; i < mean_.size(); ++i)
    s << count_[i] << ' ' << mean_[i] << '\n';
  s << "end\n";
  out << s.str();
}

void CurriculumSampler::load(std::istream& in) {
  std::string tag;
  std::getline(in, tag);
  if (tag != kStateTag) {
    throw Error("curriculum sampler: the saved state is not a curriculum sampler's (found '" + tag +
                "')");
  }
  std::string word;
  std::size_t features = 0, cells = 0;
  std::int64_t episodes = 0;
  int bins = 0;
  if (!(in >> word) || word != "features" || !(in >> features))
    bad_state("malformed header");
  if (features != active_.size()) {
    bad_state("it is for " + std::to_string(features) + " varying context features, this run has " +
              std::to_string(active_.size()));
  }
  if (!(in >> word) || word != "episodes" || !(in >> episodes) || !(in >> word) || word != "bins" ||
      !(in >> bins) || !(in >> word) || word != "cells" || !(in >> cells)) {
    bad_state("malformed header");
  }
  if (episodes < 0)
    bad_state("negative episode count");
  if (bins < 1 || bins > options_.bins_final) {
    bad_state("it has " + std::to_string(bins) + " bins per feature, this run allows 1.." +
              std::to_string(options_.bins_final));
  }
  if (cells != cells_for(bins, active_.size()))
    bad_state("the cell count does not match the bins");
  std::vector<double> mean(cells), count(cells);
  for (std::size_t i = 0; i < cells; ++i) {
    if (!(in >> count[i] >> mean[i]) || !std::isfinite(count[i]) || count[i] < 0 ||
        !std::isfinite(mean[i])) {
      bad_state("malformed statistics of cell " + std::to_string(i));
    }
  }
  if (!(in >> word) || word != "end")
    bad_state("missing end marker");
  std::getline(in, word);  // the rest of the last line
  bins_ = bins;
  episodes_ = episodes;
  mean_ = std::move(mean);
  count_ = std::move(count);
  update_probabilities();
}

}  // namespace bcpo::plugins
