// The env of a trained run on another backend (see engine_transfer.hpp).
#include "bcpo/engine_transfer.hpp"

#include <optional>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/text.hpp"

namespace bcpo {
namespace {

// The run's env section for `target`: the keys it declares, taken from the trained section;
// `dropped` gets the others.
ConfigNode env_section_for(const ConfigNode& trained, const PluginRecord& target,
                           std::vector<std::string>& dropped) {
  ConfigNode section = ConfigNode::map(trained.location());
  const Location where{"--backend", 0, 0};
  section.set("backend", ConfigNode::scalar(target.entry.name, where), where);
  for (const auto& e : trained.entries()) {
    if (e.key == "backend")
      continue;
    if (target.entry.schema.find(e.key) != nullptr || target.entry.schema.other_keys())
      section.set(e.key, e.value, e.key_location);
    else
      dropped.push_back("env." + e.key);
  }
  return section;
}

// A mixture run's context space with the engine feature pinned to `backend`.
ContextSpace pin_engine(const ContextSpace& space, std::size_t engine, const std::string& backend) {
  const ContextFeature& feature = space[engine];
  const std::optional<int> index = feature.category_index(backend);
  if (!index) {
    throw Error(
        fmt::format("--backend {}: the run was trained on the mixture of {}; pick one of them",
                    backend, join(feature.categories)));
  }
  std::vector<ContextFeature> features = space.features();
  ContextFeature& pinned = features[engine];
  const Range only{static_cast<double>(*index), static_cast<double>(*index)};
  pinned.default_value = *index;
  pinned.ood = pinned.extreme = only;
  if (!pinned.train.contains(*index))
    pinned.train = only;  // outside the run's engines: every point is out of distribution
  return ContextSpace(std::move(features));
}

}  // namespace

TransferEnv env_on_backend(const RunModel& model, const std::string& backend) {
  const ContextSpace& space = model.run.context_space;
  const EnvInfo& trained = model.run.eval_env->info();
  TransferEnv out{model.run.eval_env, trained.backend, space, {}};
  if (backend.empty() || backend == trained.backend)
    return out;
  out.backend = backend;
  const std::optional<std::size_t> engine = space.find(kEngineFeature);
  if (engine && space[*engine].categorical()) {
    out.grid_space = pin_engine(space, *engine, backend);
    return out;
  }
  const PluginRecord& target = model.registry->find(PluginKind::env_backend, backend);
  const ConfigNode* section = model.config.find("env");
  if (section == nullptr)
    throw Error("--backend " + backend + ": the run's config has no env section");
  ConfigNode swapped = env_section_for(*section, target, out.dropped_keys);
  try {
    out.env = model.registry->make_env(swapped, "env");
  } catch (const std::exception& e) {
    throw Error(fmt::format("--backend {}: cannot simulate this run's task '{}': {}", backend,
                            trained.task, e.what()));
  }
  const std::string why = env_difference(trained, out.env->info());
  if (!why.empty()) {
    throw Error(fmt::format("--backend {}: cannot evaluate a policy trained on {} there: {}",
                            backend, trained.backend, why));
  }
  return out;
}

}  // namespace bcpo
