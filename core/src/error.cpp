#include "bcpo/error.hpp"

namespace bcpo {

// The key functions: the vtables and type information of the exception types are emitted here.
Error::~Error() = default;
ConfigError::~ConfigError() = default;
PluginError::~PluginError() = default;
ContextError::~ContextError() = default;

void rethrow_as_core_error() {
  try {
    throw;
  } catch (const ConfigError& e) {
    throw ConfigError(e.what());
  } catch (const PluginError& e) {
    throw PluginError(e.what());
  } catch (const ContextError& e) {
    throw ContextError(e.what());
  } catch (const std::exception& e) {
    throw Error(e.what());
  } catch (...) {
    throw Error("unknown exception");
  }
}

}  // namespace bcpo
