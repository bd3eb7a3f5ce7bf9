// Claims a plugin API version this bcpo does not speak; its manifest must never be called.
#include <cstdlib>

#include "sampler_stub.hpp"

extern "C" BCPO_PLUGIN_EXPORT const bcpo::BcpoPluginAbi* bcpo_plugin_abi() noexcept {
  static constexpr bcpo::BcpoPluginAbi abi = [] {
    auto a = bcpo::current_plugin_abi();
    a.api_version += 100;
    return a;
  }();
  return &abi;
}

extern "C" BCPO_PLUGIN_EXPORT const bcpo::PluginManifest* bcpo_plugin_manifest() {
  std::abort();  // the registry must stop at the version check
}
