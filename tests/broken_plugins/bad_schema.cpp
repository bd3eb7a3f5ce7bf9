// Schemas the registry refuses at load: a default outside its own bound (every run would write
// it into its config, and fail at its resume or eval), and a key the framework owns in a
// context sampler's section ('train': the ranges).
#include <memory>

#include "sampler_stub.hpp"

namespace {

bcpo::PluginEntry with_schema(const char* name, bcpo::ConfigSchema schema) {
  return bcpo::context_sampler_plugin(
      name, "0.0.1", "a sampler with a broken schema", std::move(schema),
      [](const bcpo::ConfigSection&, const bcpo::SamplerArgs& args) {
        return std::make_unique<bcpo::test::FixedSampler>(args.context_space);
      });
}

}  // namespace

static bcpo::PluginManifest manifest() {
#if defined(BCPO_BAD_SCHEMA_RESERVED)
  bcpo::ConfigSchema schema;
  schema.number("train", 1.0, "shadows the framework's train ranges");
  return {{with_schema("owns_train", std::move(schema))}};
#else
  bcpo::ConfigSchema schema;
  schema.number("y", 5.0, "a weight in [0, 1]").at_least(0).at_most(1);
  return {{with_schema("bad_default", std::move(schema))}};
#endif
}
BCPO_PLUGIN(manifest)
