#pragma once
// The exception types of the framework. Every message says what went wrong and where: a file and
// line for configs, a library path and plugin name for plugins.
#include <stdexcept>
#include <string>
#include "bcpo/export.hpp"

namespace bcpo {

// Base of every error the framework raises on purpose.
class BCPO_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad configuration: unknown key, wrong type, out-of-range value, missing key, bad override.
class BCPO_API ConfigError : public Error {
 public:
  using Error::Error;
};

// A plugin that cannot be found, loaded, version-checked or instantiated.
class BCPO_API PluginError : public Error {
 public:
  using Error::Error;
};

// A context value outside a feature's validity bounds, or an unknown feature name.
class BCPO_API ContextError : public Error {
 public:
  using Error::Error;
};

}  // namespace bcpo
