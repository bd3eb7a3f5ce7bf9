#include "bcpo/window_plan.hpp"

#include <cmath>

#include <fmt/format.h>

#include "bcpo/error.hpp"

namespace bcpo {

WindowActions parse_window_actions(const std::string& text) {
  if (text == "policy")
    return WindowActions::policy;
  if (text == "probe")
    return WindowActions::probe;
  throw Error("window_actions: expected 'policy' or 'probe', got '" + text + "'");
}

const char* to_string(WindowActions actions) {
  return actions == WindowActions::probe ? "probe" : "policy";
}

ProbeActions::ProbeActions(std::uint64_t seed, const BoxSpace& bounds, double scale)
    : bounds_(bounds), scale_(scale), rng_(Rng::derive(seed, "window-probe")) {
  if (!(scale > 0 && scale <= 1))
    throw Error(fmt::format("train.probe_scale: {} is not in (0, 1]", scale));
  bounds_.check("the probe's action space");
  for (std::size_t i = 0; i < bounds_.dim(); ++i) {
    if (!std::isfinite(bounds_.low[i]) || !std::isfinite(bounds_.high[i])) {
      throw Error(fmt::format(
          "train.window_actions: probe needs a bounded action space; action {} has bounds "
          "[{}, {}]",
          i, bounds_.low[i], bounds_.high[i]));
    }
  }
}

std::span<const float> ProbeActions::at(int step) {
  if (step < 0)
    throw Error(fmt::format("ProbeActions: step {}", step));
  const std::size_t dim = bounds_.dim();
  while (actions_.size() < (static_cast<std::size_t>(step) + 1) * dim) {
    for (std::size_t i = 0; i < dim; ++i) {
      const double low = bounds_.low[i], high = bounds_.high[i];
      if (scale_ == 1.0) {
        actions_.push_back(static_cast<float>(rng_.uniform(low, high)));
      } else {
        const double middle = 0.5 * (low + high), half = 0.5 * scale_ * (high - low);
        actions_.push_back(static_cast<float>(rng_.uniform(middle - half, middle + half)));
      }
    }
  }
  return {actions_.data() + static_cast<std::size_t>(step) * dim, dim};
}

}  // namespace bcpo
