// A well-formed plugin reusing the name 'uniform', to test that earlier folders shadow later ones.
#include "sampler_stub.hpp"
static bcpo::PluginManifest manifest() {
  return {{bcpo::test::fixed_sampler_entry("uniform", "a stand-in that shadows the real uniform")}};
}
BCPO_PLUGIN(manifest)
