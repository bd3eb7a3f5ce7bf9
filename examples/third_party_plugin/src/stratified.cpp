// `stratified` context sampler: splits each feature's train range into `strata` equal cells and
// visits the cells of the grid in a fixed cycle, drawing uniformly inside each cell. Over a
// cycle every region of the context space is covered exactly once, so its marginal is uniform
// (and so is probability()), with less clumping than independent uniform draws.
#include <istream>
#include <memory>
#include <ostream>
#include <string>

#include "bcpo/error.hpp"
#include "bcpo/plugin.hpp"

namespace {

class StratifiedSampler final : public bcpo::ContextSampler {
 public:
  StratifiedSampler(bcpo::ContextSpace space, int strata)
      : space_(std::move(space)), strata_(strata) {
    for (const auto& f : space_.features()) {
      if (f.train.width() > 0) {
        density_ /= f.train.width();
        cells_ *= strata_;
      }
    }
  }

  bcpo::Context sample(bcpo::Rng& rng) override {
    bcpo::Context c;
    std::int64_t cell = next_ % cells_;
    ++next_;
    for (const auto& f : space_.features()) {
      if (f.train.width() <= 0) {
        c.values.push_back(f.train.low);
        continue;
      }
      const auto index = static_cast<double>(cell % strata_);
      cell /= strata_;
      const double width = f.train.width() / strata_;
      c.values.push_back(f.train.low + width * (index + rng.uniform()));
    }
    return c;
  }

  void observe(const bcpo::Context&, double) override {}

  double probability(const bcpo::Context& c) const override {
    for (std::size_t i = 0; i < space_.size(); ++i) {
      if (!space_[i].train.contains(c.values.at(i)))
        return 0.0;
    }
    return density_;
  }

  void save(std::ostream& out) const override { out << "stratified-v1 " << next_ << '\n'; }
  void load(std::istream& in) override {
    std::string tag;
    std::int64_t next = 0;
    if (!(in >> tag >> next) || tag != "stratified-v1" || next < 0) {
      throw bcpo::Error("stratified sampler: saved state is missing or not a stratified sampler's");
    }
    next_ = next;
  }

 private:
  bcpo::ContextSpace space_;
  int strata_;
  std::int64_t cells_ = 1;
  std::int64_t next_ = 0;
  double density_ = 1.0;
};

bcpo::PluginManifest manifest() {
  bcpo::ConfigSchema schema;
  schema.integer("strata", 4, "cells per feature; the grid has strata^features cells")
      .at_least(1)
      .at_most(64);
  return {{bcpo::context_sampler_plugin(
      "stratified", "1.0.0", "cycles through a grid of cells of the train ranges", schema,
      [](const bcpo::ConfigSection& cfg, const bcpo::SamplerArgs& args) {
        return std::make_unique<StratifiedSampler>(args.context_space,
                                                   static_cast<int>(cfg.integer("strata")));
      })}};
}

}  // namespace

BCPO_PLUGIN(manifest)
