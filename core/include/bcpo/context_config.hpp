#pragma once
// Binding a config's `context:` section to an environment's context features.
//
//   context:
//     sampler: uniform
//     train: {pole_mass: [0.05, 0.2], cart_mass: 1.0}   # a range, or one value to fix a feature
//     eval:  {pole_mass: [0.025, 0.25]}                 # the out-of-distribution range
//
// Features not named keep the environment's ranges. An unknown feature, a malformed range, or a
// range outside the feature's validity bounds is a ConfigError with the file and line.
#include <string>

#include "bcpo/config.hpp"
#include "bcpo/context.hpp"

namespace bcpo {

ContextSpace configure_context_space(const ContextSpace& env_space, const ConfigNode& context,
                                     const std::string& path = "context");

}  // namespace bcpo
