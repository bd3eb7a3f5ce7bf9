#include "sampler_stub.hpp"
static bcpo::PluginManifest manifest() {
  return {{bcpo::test::fixed_sampler_entry("twin", "first of two libraries with one name")}};
}
BCPO_PLUGIN(manifest)
