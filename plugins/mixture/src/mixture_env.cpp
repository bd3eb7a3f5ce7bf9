#include "mixture_env.hpp"

#include <algorithm>
#include <cmath>

#include "bcpo/error.hpp"
#include "bcpo/text.hpp"

namespace bcpo::plugins {

namespace {

// The mixture's own keys; every other key goes to each backend.
const std::vector<std::string>& own_keys() {
  static const std::vector<std::string> keys{"backend", "backends", "weights", "options"};
  return keys;
}

}  // namespace

MixtureEnv::MixtureEnv(std::vector<std::string> names, std::vector<std::shared_ptr<Env>> parts,
                       std::vector<double> weights)
    : names_(std::move(names)), parts_(std::move(parts)) {
  if (parts_.empty() || parts_.size() != names_.size())
    throw Error("mixture: needs one backend name per part");
  info_ = parts_.front()->info();
  info_.backend = "mixture";
  std::vector<ContextFeature> features = info_.context_space.features();
  if (info_.context_space.find(kEngineFeature))
    throw Error(std::string("mixture: the task already has a context feature '") + kEngineFeature +
                "'");
  ContextFeature engine;
  engine.name = kEngineFeature;
  engine.description = "physics engine of the episode (" + join(names_) + ")";
  engine.default_value = 0.0;
  const Range all{0.0, static_cast<double>(names_.size()) - 1.0};
  engine.valid = engine.train = engine.ood = engine.extreme = all;
  engine.categories = names_;
  engine.category_weights = std::move(weights);
  features.push_back(std::move(engine));
  info_.context_space = ContextSpace(std::move(features));
  pending_ = info_.context_space.defaults();
  current_ = pending_;
}

std::size_t MixtureEnv::engine_of(const Context& context) const {
  return static_cast<std::size_t>(context.values.back());
}

void MixtureEnv::apply_context(const Context& context) {
  Context part = context;
  part.values.pop_back();
  parts_[engine_of(context)]->set_context(part);
  pending_ = context;
}

void MixtureEnv::seed(std::uint64_t seed) {
  // Every part: a seed then a change of engine must still give the seeded episode.
  for (auto& p : parts_)
    p->seed(seed);
}

void MixtureEnv::reset(Eigen::VectorXf& observation) {
  const std::size_t engine = engine_of(pending_);
  parts_[engine]->reset(observation);
  active_ = engine;
  current_ = pending_;
  in_episode_ = true;
}

void MixtureEnv::step(std::span<const float> action, StepResult& result) {
  // Before the first reset, and after an episode's end, the part refuses the step itself.
  parts_[active_]->step(action, result);
  if (result.done())
    in_episode_ = false;
}

double MixtureEnv::total_mass() const {
  return parts_[in_episode_ ? active_ : engine_of(pending_)]->total_mass();
}

const std::string& MixtureEnv::engine() const {
  return names_[in_episode_ ? active_ : engine_of(pending_)];
}

ConfigSchema mixture_schema() {
  ConfigSchema schema;
  schema.strings("backends", {}, "the env backends of the mixture, in the engine feature's order")
      .make_required()
      .items(1, 16);
  schema
      .optional("weights", ParamType::number_list,
                "each backend's probability weight when the engine is drawn (default: equal)")
      .at_least(0);
  schema.optional("options", ParamType::mapping,
                  "keys for one backend only: options: {bullet: {solver_iterations: 80}}");
  schema.accept_other_keys("handed to every backend (task, max_steps, reset_noise_scale, ...)");
  return schema;
}

std::unique_ptr<Env> make_mixture_env(const ConfigSection& cfg, const EnvArgs& args) {
  if (!args.make_env)
    throw Error("mixture: the host gave no way to make its backends (EnvArgs::make_env)");
  const ConfigNode& section = cfg.node();
  const std::vector<std::string> names = cfg.strings("backends");
  const ConfigNode& listed = *section.find("backends");
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Location& where = listed.items()[i].location();
    if (names[i] == "mixture") {
      throw ConfigError(where.str() + ": key '" + cfg.path() +
                        ".backends': a mixture cannot contain itself");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (names[j] == names[i]) {
        throw ConfigError(where.str() + ": key '" + cfg.path() + ".backends': '" + names[i] +
                          "' is listed twice");
      }
    }
  }
  std::vector<double> weights;
  if (cfg.has("weights")) {
    weights = cfg.numbers("weights");
    if (weights.size() != names.size()) {
      cfg.fail("weights", std::to_string(weights.size()) + " weights for " +
                              std::to_string(names.size()) + " backends");
    }
    double total = 0;
    for (double w : weights)
      total += w;
    if (!(total > 0) || !std::isfinite(total))
      cfg.fail("weights", "the weights must have a positive, finite sum");
  }
  const ConfigNode* options = section.find("options");
  if (options != nullptr) {
    if (!options->is_map())
      cfg.fail("options", "expected a map of backend names to maps of keys");
    for (const auto& e : options->entries()) {
      if (std::find(names.begin(), names.end(), e.key) == names.end()) {
        const std::string close = closest_match(e.key, names);
        throw ConfigError(e.key_location.str() + ": key '" + cfg.path() + ".options." + e.key +
                          "': '" + e.key + "' is not one of the mixture's backends (" +
                          join(names) + ")" +
                          (close.empty() ? "" : "; did you mean '" + close + "'?"));
      }
      if (!e.value.is_map()) {
        throw ConfigError(e.value.location().str() + ": key '" + cfg.path() + ".options." + e.key +
                          "': expected a map of that backend's keys, got " + e.value.describe());
      }
    }
  }

  std::vector<std::shared_ptr<Env>> parts;
  for (std::size_t i = 0; i < names.size(); ++i) {
    ConfigNode part = ConfigNode::map(section.location());
    const Location& name_at = listed.items()[i].location();
    part.set("backend", ConfigNode::scalar(names[i], name_at), name_at);
    for (const auto& e : section.entries()) {
      if (std::find(own_keys().begin(), own_keys().end(), e.key) == own_keys().end())
        part.set(e.key, e.value, e.key_location);
    }
    if (options != nullptr) {
      if (const ConfigNode* own = options->find(names[i])) {
        for (const auto& e : own->entries()) {
          if (e.key == "backend") {
            throw ConfigError(e.key_location.str() + ": key '" + cfg.path() + ".options." +
                              names[i] + ".backend': the backend is the options' key itself");
          }
          part.set(e.key, e.value, e.key_location);
        }
      }
    }
    try {
      parts.push_back(args.make_env(part, cfg.path()));
    } catch (const ConfigError& e) {
      throw ConfigError(std::string(e.what()) + " (in the mixture's backend '" + names[i] + "')");
    } catch (const PluginError& e) {
      throw PluginError(std::string(e.what()) + " (in the mixture's backend '" + names[i] + "')");
    }
    const std::string why = env_difference(parts.front()->info(), parts.back()->info());
    if (!why.empty()) {
      throw ConfigError(name_at.str() + ": key '" + cfg.path() + ".backends': backend '" +
                        names[i] + "' cannot join a mixture with '" + names.front() + "': " + why);
    }
  }
  return std::make_unique<MixtureEnv>(names, std::move(parts), std::move(weights));
}

}  // namespace bcpo::plugins
