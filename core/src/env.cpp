#include "bcpo/env.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "bcpo/text.hpp"

namespace bcpo {

namespace {

std::string range_text(const Range& r) {
  std::ostringstream out;
  out << "[" << r.low << ", " << r.high << "]";
  return out.str();
}

std::string dims_text(const BoxSpace& space) {
  return std::to_string(space.dim()) + " values";
}

}  // namespace

std::string env_difference(const EnvInfo& a, const EnvInfo& b) {
  if (a.task != b.task)
    return "it simulates task '" + b.task + "', not '" + a.task + "'";
  if (a.observation_space.dim() != b.observation_space.dim()) {
    return "its observation has " + dims_text(b.observation_space) + ", " + a.backend + "'s " +
           dims_text(a.observation_space);
  }
  if (a.action_space.dim() != b.action_space.dim())
    return "its action has " + dims_text(b.action_space) + ", " + a.backend + "'s " +
           dims_text(a.action_space);
  for (std::size_t i = 0; i < a.action_space.dim(); ++i) {
    if (a.action_space.low[i] != b.action_space.low[i] ||
        a.action_space.high[i] != b.action_space.high[i])
      return "its action bounds differ at index " + std::to_string(i);
  }
  for (std::size_t i = 0; i < a.observation_space.dim(); ++i) {
    if (a.observation_space.low[i] != b.observation_space.low[i] ||
        a.observation_space.high[i] != b.observation_space.high[i])
      return "its observation bounds differ at index " + std::to_string(i);
  }
  const auto& fa = a.context_space.features();
  const auto& fb = b.context_space.features();
  std::vector<std::string> na, nb;
  for (const auto& f : fa)
    na.push_back(f.name);
  for (const auto& f : fb)
    nb.push_back(f.name);
  if (na != nb)
    return "its context features are (" + join(nb) + "), " + a.backend + "'s (" + join(na) + ")";
  for (std::size_t i = 0; i < fa.size(); ++i) {
    const auto differs = [](const ContextFeature& x, const ContextFeature& y) {
      return x.default_value != y.default_value || x.valid != y.valid || x.train != y.train ||
             x.ood != y.ood || x.extreme != y.extreme || x.categories != y.categories;
    };
    if (differs(fa[i], fb[i])) {
      return "its context feature '" + fa[i].name + "' has other bounds (valid " +
             range_text(fb[i].valid) + ", " + a.backend + "'s " + range_text(fa[i].valid) +
             ") or default";
    }
  }
  if (std::abs(a.dt - b.dt) > 1e-12 * std::max(1.0, std::abs(a.dt))) {
    std::ostringstream out;
    out << "its control step is " << b.dt << " s, " << a.backend << "'s " << a.dt << " s";
    return out.str();
  }
  if (a.max_steps != b.max_steps) {
    return "its time limit is " + std::to_string(b.max_steps) + " steps, " + a.backend + "'s " +
           std::to_string(a.max_steps);
  }
  return "";
}

}  // namespace bcpo
