#pragma once
// The exception types of the framework. Every message says what went wrong and where: a file and
// line for configs, a library path and plugin name for plugins.
//
// Each class has its destructor defined in the core library (its key function), so its vtable,
// type information and destructor live in libbcpo_core only: an exception thrown by a plugin's
// code and caught after that plugin was unloaded (objects made by a plugin keep it loaded only as
// long as they live) still points into loaded code. rethrow_as_core_error() copies any other
// exception into one of these types, for boundaries past which plugins may go away.
#include <stdexcept>
#include <string>
#include "bcpo/export.hpp"

namespace bcpo {

// Base of every error the framework raises on purpose.
class BCPO_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  ~Error() override;
};

// Bad configuration: unknown key, wrong type, out-of-range value, missing key, bad override.
class BCPO_API ConfigError : public Error {
 public:
  using Error::Error;
  ~ConfigError() override;
};

// A plugin that cannot be found, loaded, version-checked or instantiated.
class BCPO_API PluginError : public Error {
 public:
  using Error::Error;
  ~PluginError() override;
};

// A context value outside a feature's validity bounds, or an unknown feature name.
class BCPO_API ContextError : public Error {
 public:
  using Error::Error;
  ~ContextError() override;
};

// Inside a catch block: throws a copy of the exception being handled as a core-owned type
// (ConfigError, PluginError, ContextError or Error, with the same message; "unknown exception"
// for a non-standard one). Call it where the objects that threw are still alive.
[[noreturn]] BCPO_API void rethrow_as_core_error();

}  // namespace bcpo
