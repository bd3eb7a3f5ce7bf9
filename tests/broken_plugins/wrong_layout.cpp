// The right API version but other struct sizes: what a plugin built with another compiler or a
// patched SDK would look like.
#include <cstdlib>

#include "sampler_stub.hpp"

extern "C" BCPO_PLUGIN_EXPORT const bcpo::BcpoPluginAbi* bcpo_plugin_abi() noexcept {
  static constexpr bcpo::BcpoPluginAbi abi = [] {
    auto a = bcpo::current_plugin_abi();
    a.entry_size += 8;
    a.compiler = "an imaginary compiler 0.1";
    return a;
  }();
  return &abi;
}

extern "C" BCPO_PLUGIN_EXPORT const bcpo::PluginManifest* bcpo_plugin_manifest() {
  std::abort();
}
