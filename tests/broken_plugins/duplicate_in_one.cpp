// One library declaring the same name twice.
#include "sampler_stub.hpp"
static bcpo::PluginManifest manifest() {
  return {{bcpo::test::fixed_sampler_entry("same", "one"),
           bcpo::test::fixed_sampler_entry("same", "two")}};
}
BCPO_PLUGIN(manifest)
