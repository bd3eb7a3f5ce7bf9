#include "uniform_sampler.hpp"

#include <istream>
#include <ostream>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::plugins {

namespace {
constexpr const char* kStateTag = "bcpo-uniform-sampler-v1";
}

UniformSampler::UniformSampler(ContextSpace space) : space_(std::move(space)) {
  for (const auto& f : space_.features()) {
    if (f.train.width() > 0 && !f.categorical())
      density_ /= f.train.width();
  }
}

Context UniformSampler::sample(Rng& rng) {
  Context c;
  c.values.reserve(space_.size());
  for (const auto& f : space_.features()) {
    if (f.categorical())
      c.values.push_back(draw_category(f, rng));
    else
      c.values.push_back(f.train.width() > 0 ? rng.uniform(f.train.low, f.train.high)
                                             : f.train.low);
  }
  return c;
}

double UniformSampler::probability(const Context& context) const {
  if (context.values.size() != space_.size()) {
    throw ContextError("uniform sampler: context has " + std::to_string(context.values.size()) +
                       " values, expected " + std::to_string(space_.size()));
  }
  double p = density_;
  for (std::size_t i = 0; i < space_.size(); ++i) {
    if (!space_[i].train.contains(context.values[i]))
      return 0.0;
    if (space_[i].categorical())
      p *= space_[i].category_probability(context.values[i]);
  }
  return p;
}

// The sampler has no adaptive state; the tag makes loading another sampler's state an error.
void UniformSampler::save(std::ostream& out) const {
  out << kStateTag << '\n';
}

void UniformSampler::load(std::istream& in) {
  std::string tag;
  std::getline(in, tag);
  if (tag != kStateTag) {
    throw Error("uniform sampler: the saved state is not a uniform sampler's (found '" + tag +
                "')");
  }
}

}  // namespace bcpo::plugins
