// Passes the ABI check, then throws while building its table.
#include <stdexcept>

#include "sampler_stub.hpp"

static bcpo::PluginManifest manifest() {
  throw std::runtime_error("deliberate failure in the manifest");
}
BCPO_PLUGIN(manifest)
