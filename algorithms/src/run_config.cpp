#include "bcpo/run_config.hpp"

#include <algorithm>
#include <cctype>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "bcpo/context_config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/parallel.hpp"
#include "bcpo/train_options.hpp"

namespace bcpo {

namespace fs = std::filesystem;

ConfigSchema top_level_schema() {
  ConfigSchema s;
  s.string("name", "bcpo", "run name; results go to runs/<name>/seed<seed>/");
  s.integer("seed", 0, "seed of every random stream of the run").at_least(0);
  s.strings("plugin_path", {}, "extra plugin folders, relative to the config file");
  s.optional("env", ParamType::mapping, "environment: backend, task and the backend's keys")
      .make_required();
  s.optional("context", ParamType::mapping, "context sampler and the train/eval ranges");
  s.optional("encoder", ParamType::mapping, "context encoder (kl, infonce, dr, oracle)");
  s.optional("agent", ParamType::mapping, "off-policy agent (sac, td3)");
  s.optional("train", ParamType::mapping, "training loop settings");
  return s;
}

ConfigNode load_run_config(const std::optional<fs::path>& file,
                           const std::vector<std::string>& overrides) {
  ConfigNode root = file ? load_config_file(*file)
                         : load_config_text(embedded_default_config(), "<embedded default config>",
                                            fs::current_path());
  std::map<std::string, std::string> given;  // dotted key -> the override that set it
  // A section's plugin first (`agent.name=td3` drops sac's keys), then the keys set on it, in
  // whichever order they were given.
  std::vector<std::string> ordered_overrides = overrides;
  std::stable_partition(ordered_overrides.begin(), ordered_overrides.end(), [](const auto& o) {
    const std::string key = o.substr(0, o.find('='));
    return key.size() > 5 && key.compare(key.size() - 5, 5, ".name") == 0;
  });
  for (const auto& o : ordered_overrides) {
    const std::string key = o.substr(0, o.find('='));
    if (const auto [it, inserted] = given.emplace(key, o); !inserted) {
      throw ConfigError("command-line overrides '" + it->second + "' and '" + o + "' both set '" +
                        key + "'; give it once");
    }
    apply_override(root, o);
  }
  validate_section(root, "", top_level_schema(), "the run config");
  // The name is a folder under runs/: one plain name, never a path out of it.
  const ConfigNode& name = *root.find("name");
  const std::string& text = name.text();
  if (!is_plain_name(text)) {
    throw ConfigError(name.location().str() + ": key 'name': '" + text +
                      "' is not a plain run name (letters, digits, '_', '-', '.', '+'; not "
                      "starting with '.'): runs go to runs/<name>/seed<seed>/");
  }
  ConfigNode* train = root.find("train");
  if (train == nullptr) {
    train = &root.set("train", ConfigNode::map(Location{"<default>", 0, 0}),
                      Location{"<default>", 0, 0});
  }
  validate_section(*train, "train", train_schema(), "the trainer");
  // Print and save the sections in one canonical order, whatever order the files used.
  ConfigNode ordered = ConfigNode::map(root.location());
  for (const auto& key : top_level_schema().keys()) {
    if (const auto* e = root.find_entry(key))
      ordered.set(e->key, e->value, e->key_location);
  }
  return ordered;
}

std::vector<fs::path> config_plugin_path(const ConfigNode& root) {
  std::vector<fs::path> out;
  const ConfigNode* list = root.find("plugin_path");
  if (list == nullptr || !list->is_sequence())
    return out;
  for (const auto& item : list->items()) {
    fs::path p(item.text());
    // Relative to the config file that named it, when it came from a file.
    const fs::path origin(item.location().file);
    if (p.is_relative() && item.location().line > 0 && fs::exists(origin)) {
      p = fs::absolute(origin).parent_path() / p;
    }
    out.push_back(p.lexically_normal());
  }
  return out;
}

namespace {

// train.threads (validated by load_run_config; 1 where a caller gave no train section).
int run_threads(const ConfigNode& root) {
  const ConfigNode* train = root.find("train");
  const ConfigNode* threads = train ? train->find("threads") : nullptr;
  return threads ? static_cast<int>(parse_integer(*threads).value_or(1)) : 1;
}

// AgentArgs::planned_updates: (total_steps - warmup_steps) x updates_per_step of the validated
// train section; 0 where a caller gave none.
std::int64_t planned_updates(const ConfigNode& root) {
  const ConfigNode* train = root.find("train");
  const auto integer = [&](const char* key) -> std::optional<std::int64_t> {
    const ConfigNode* value = train ? train->find(key) : nullptr;
    return value ? parse_integer(*value) : std::nullopt;
  };
  const auto total = integer("total_steps"), warmup = integer("warmup_steps"),
             per_step = integer("updates_per_step");
  if (!total || !warmup || !per_step)
    return 0;
  std::int64_t updates = 0;
  // Saturates: a horizon past 2^63 updates is one no run reaches.
  if (__builtin_mul_overflow(std::max<std::int64_t>(0, *total - *warmup), *per_step, &updates))
    return std::numeric_limits<std::int64_t>::max();
  return updates;
}

// The memoized object for `key`, made by `make` when it is new; without a memo, always made. The
// memo holds a few objects only (networks are large; grids vary their last axis fastest).
template <class T, class Make>
std::shared_ptr<T> memoized(std::map<std::string, std::shared_ptr<T>>* memo, const std::string& key,
                            Make&& make) {
  if (memo == nullptr)
    return make();
  if (auto it = memo->find(key); it != memo->end())
    return it->second;
  if (memo->size() >= 8)
    memo->clear();
  return (*memo)[key] = make();
}

// A validated section's text without its real-valued keys (learning rates, coefficients): what
// decides an object's shape. Their values were checked against the schema already.
std::string shape_key(const Registry& registry, PluginKind kind, const ConfigNode& section) {
  const ConfigNode* name = section.find(Registry::name_key(kind));
  const PluginRecord* record = name ? registry.try_find(kind, name->text()) : nullptr;
  if (record == nullptr)
    return to_yaml(section);
  ConfigNode copy = section;
  for (const auto& spec : record->entry.schema.params()) {
    if (spec.type == ParamType::number)
      copy.erase(spec.key);
  }
  return to_yaml(copy);
}

// train.window_actions and train.probe_seed (validated by load_run_config; a model config of a
// run from before them has neither: the policy filled its windows).
void read_window_actions(const ConfigNode& root, RunComponents& run, const EnvInfo& info) {
  const ConfigNode* train = root.find("train");
  const ConfigNode* actions = train ? train->find("window_actions") : nullptr;
  if (actions == nullptr || !actions->is_scalar())
    return;
  run.window.actions = parse_window_actions(actions->text());
  if (run.window.actions == WindowActions::policy)
    return;
  if (run.encoder == nullptr || run.encoder->window_length() == 0) {
    throw ConfigError(actions->location().str() +
                      ": key 'train.window_actions': 'probe' plays a probe sequence while the "
                      "encoder's window fills; this run's encoder reads no window (" +
                      (run.encoder == nullptr ? std::string("it has no encoder section")
                                              : "its encoder has window length 0") +
                      ")");
  }
  if (!info.action_space.bounded()) {
    throw ConfigError(actions->location().str() +
                      ": key 'train.window_actions': 'probe' draws its actions uniformly over "
                      "the action bounds, and " +
                      info.task + "'s action space is unbounded");
  }
  const ConfigNode* seed = train->find("probe_seed");
  run.window.probe_seed =
      seed ? static_cast<std::uint64_t>(parse_integer(*seed).value_or(0)) : std::uint64_t{0};
  if (const ConfigNode* scale = train->find("probe_scale"))
    run.window.probe_scale = parse_number(*scale).value_or(1.0);
  run.window.action_bounds = info.action_space;
}

}  // namespace

ConfigNode with_absolute_plugin_path(const ConfigNode& root) {
  ConfigNode config = root;
  if (config.find("plugin_path") != nullptr) {
    ConfigNode paths = ConfigNode::sequence(config.location());
    for (const auto& p : config_plugin_path(root))
      paths.push_back(ConfigNode::scalar(fs::absolute(p).string(), config.location()));
    config.set("plugin_path", paths, config.location());
  }
  return config;
}

RunComponents resolve_run(ConfigNode& root, const Registry& registry, ResolveMemo* memo) {
  RunComponents run;
  ConfigNode& env_section = *root.find("env");
  // Validation (and defaults) first: the memo's keys are the validated sections.
  if (memo != nullptr)
    registry.resolve(PluginKind::env_backend, env_section, "env");
  const std::string env_key = memo ? to_yaml(env_section) : std::string();
  run.env = memoized(memo ? &memo->envs : nullptr, env_key,
                     [&] { return registry.make_env(env_section, "env"); });
  run.eval_env = memo ? run.env : registry.make_env(env_section, "env");
  const EnvInfo& info = run.env->info();

  ConfigNode* context = root.find("context");
  if (context == nullptr) {
    const Location where{"<default>", 0, 0};
    context = &root.set("context", ConfigNode::map(where), where);
  }
  if (context->find("sampler") == nullptr) {
    context->set("sampler", ConfigNode::scalar("uniform", Location{"<default>", 0, 0}),
                 Location{"<default>", 0, 0});
  }
  run.context_space = configure_context_space(info.context_space, *context, "context");
  if (memo != nullptr)
    registry.resolve(PluginKind::context_sampler, *context, "context");
  const std::string context_key = memo ? env_key + "\n--\n" + to_yaml(*context) : std::string();
  run.sampler = memoized(memo ? &memo->samplers : nullptr, context_key, [&] {
    return registry.make_context_sampler(*context, SamplerArgs{run.context_space}, "context");
  });

  const auto seed = static_cast<std::uint64_t>(*parse_integer(*root.find("seed")));
  int latent_dim = 0;
  std::string encoder_key = context_key;
  if (ConfigNode* encoder = root.find("encoder")) {
    // The encoder reads the first k steps of an episode: a window longer than the env's episodes
    // reads nothing more, only sizes a network for steps that never come.
    for (const char* key : {"window", "max_window"}) {
      const ConfigNode* k = encoder->find(key);
      const std::optional<std::int64_t> steps = k ? parse_integer(*k) : std::nullopt;
      if (steps && info.max_steps > 0 && *steps > info.max_steps) {
        throw ConfigError(k->location().str() + ": key 'encoder." + key +
                          "': " + std::to_string(*steps) + " steps is longer than an episode of " +
                          info.task + " (env time limit " + std::to_string(info.max_steps) +
                          " steps); the encoder reads the first k steps of an episode");
      }
    }
    EncoderArgs args{static_cast<int>(info.observation_space.dim()),
                     static_cast<int>(info.action_space.dim()), run.context_space, seed,
                     run_threads(root)};
    if (memo != nullptr) {
      registry.resolve(PluginKind::encoder, *encoder, "encoder");
      encoder_key += "\n--\n" + shape_key(registry, PluginKind::encoder, *encoder) +
                     "\nthreads: " + std::to_string(args.threads);
    }
    run.encoder = memoized(memo ? &memo->encoders : nullptr, encoder_key,
                           [&] { return registry.make_encoder(*encoder, args, "encoder"); });
    latent_dim = run.encoder->latent_dim();
    // Read by the trainer and every evaluation, not by the encoder (its schema declares it).
    if (const ConfigNode* start = encoder->find("window_start");
        start != nullptr && run.encoder->window_length() > 0) {
      run.window.start = static_cast<int>(parse_integer(*start).value_or(0));
      const int last = run.window.start + run.encoder->window_length();
      if (info.max_steps > 0 && last > info.max_steps) {
        throw ConfigError(fmt::format(
            "{}: key 'encoder.window_start': a window of {} steps from step {} ends at step {}, "
            "past an episode of {} (env time limit {} steps)",
            start->location().str(), run.encoder->window_length(), run.window.start, last,
            info.task, info.max_steps));
      }
    }
  }
  read_window_actions(root, run, info);
  if (ConfigNode* agent = root.find("agent")) {
    AgentArgs args{static_cast<int>(info.observation_space.dim()),
                   latent_dim,
                   info.action_space,
                   seed,
                   run_threads(root),
                   planned_updates(root)};
    std::string agent_key;
    if (memo != nullptr) {
      registry.resolve(PluginKind::agent, *agent, "agent");
      agent_key = encoder_key + "\n--\n" + shape_key(registry, PluginKind::agent, *agent) +
                  "\nplanned_updates: " + std::to_string(args.planned_updates);
    }
    run.agent = memoized(memo ? &memo->agents : nullptr, agent_key,
                         [&] { return registry.make_agent(*agent, args, "agent"); });
  }
  for (const auto& [kind, section] :
       {std::pair{PluginKind::env_backend, "env"},
        std::pair{PluginKind::context_sampler, "context"},
        std::pair{PluginKind::encoder, "encoder"}, std::pair{PluginKind::agent, "agent"}}) {
    const ConfigNode* node = root.find(section);
    const ConfigNode* name = node != nullptr ? node->find(Registry::name_key(kind)) : nullptr;
    if (name == nullptr || !name->is_scalar())
      continue;
    const PluginRecord& record = registry.find(kind, name->text());  // built above: present
    run.plugins.push_back(
        {kind, section, record.entry.name, record.entry.version, record.library_path});
  }
  return run;
}

const RunPlugin* RunComponents::plugin(PluginKind kind) const {
  for (const RunPlugin& p : plugins) {
    if (p.kind == kind)
      return &p;
  }
  return nullptr;
}

}  // namespace bcpo
