#pragma once
// What a plugin library provides, and the one macro that exports it.
//
// A plugin library (built with bcpo_add_plugin) defines a function returning a PluginManifest
// and names it in BCPO_PLUGIN:
//
//   static bcpo::PluginManifest manifest() {
//     bcpo::ConfigSchema schema;
//     schema.number("temperature", 1.0, "softmax temperature").greater_than(0);
//     return {{bcpo::context_sampler_plugin("softmax", "1.0.0", "samples bins by return",
//                                           schema, [](const bcpo::ConfigSection& cfg,
//                                                      const bcpo::SamplerArgs& args) {
//                                             return std::make_unique<Softmax>(cfg, args);
//                                           })}};
//   }
//   BCPO_PLUGIN(manifest)
//
// The registry first calls bcpo_plugin_abi() and compares the API version and the sizes of the
// manifest types with its own; only then does it call bcpo_plugin_manifest(). Factories receive
// the plugin's config section already validated against the declared schema, with defaults
// filled in; they copy what they need (the section does not outlive the call).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "bcpo/agent.hpp"
#include "bcpo/config.hpp"
#include "bcpo/context_sampler.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/env.hpp"
#include "bcpo/renderer.hpp"
#include "bcpo/version.hpp"

namespace bcpo {

enum class PluginKind { env_backend, agent, encoder, context_sampler, renderer };

// "env backend", "agent", "encoder", "context sampler"
const char* to_string(PluginKind kind);
// The plural used in listings: "env backends", ...
const char* plural(PluginKind kind);

// What the host hands an env backend's factory besides its config section.
struct EnvArgs {
  // Makes another backend's Env from a section shaped like `env:` (its `backend` key names the
  // plugin), validated against that plugin's schema with errors located at `path`: how a
  // composite backend (mixture) builds its parts from the registry without knowing them. The
  // function is valid during the factory call only; the Env it returns keeps its library loaded.
  std::function<std::shared_ptr<Env>(ConfigNode& section, const std::string& path)> make_env;
};

using EnvFactory =
    std::function<std::unique_ptr<Env>(const ConfigSection& env, const EnvArgs& args)>;
// The factory of a backend that needs nothing but its section (every engine backend).
using SimpleEnvFactory = std::function<std::unique_ptr<Env>(const ConfigSection& env)>;
using AgentFactory =
    std::function<std::unique_ptr<Agent>(const ConfigSection& agent, const AgentArgs& args)>;
using EncoderFactory =
    std::function<std::unique_ptr<Encoder>(const ConfigSection& encoder, const EncoderArgs& args)>;
using SamplerFactory = std::function<std::unique_ptr<ContextSampler>(const ConfigSection& context,
                                                                     const SamplerArgs& args)>;
using RendererFactory =
    std::function<std::unique_ptr<Renderer>(const ConfigSection& render, const RendererArgs& args)>;
using AnyFactory =
    std::variant<EnvFactory, AgentFactory, EncoderFactory, SamplerFactory, RendererFactory>;

struct PluginEntry {
  std::string name;  // the name configs use: lower case letters, digits, '_' and '-'
  PluginKind kind = PluginKind::agent;
  std::string version;      // the plugin's own version, e.g. "1.0.0"
  std::string description;  // one line
  ConfigSchema schema;      // the keys of its config section
  AnyFactory factory;
};

struct PluginManifest {
  std::vector<PluginEntry> entries;
};

PluginEntry env_backend_plugin(std::string name, std::string version, std::string description,
                               ConfigSchema schema, EnvFactory factory);
PluginEntry env_backend_plugin(std::string name, std::string version, std::string description,
                               ConfigSchema schema, SimpleEnvFactory factory);
PluginEntry agent_plugin(std::string name, std::string version, std::string description,
                         ConfigSchema schema, AgentFactory factory);
PluginEntry encoder_plugin(std::string name, std::string version, std::string description,
                           ConfigSchema schema, EncoderFactory factory);
PluginEntry context_sampler_plugin(std::string name, std::string version, std::string description,
                                   ConfigSchema schema, SamplerFactory factory);
PluginEntry renderer_plugin(std::string name, std::string version, std::string description,
                            ConfigSchema schema, RendererFactory factory);

// The binary-compatibility record a plugin exports. Plain data so it can be read safely from a
// library built against any SDK version.
struct BcpoPluginAbi {
  std::uint32_t api_version;
  std::uint32_t manifest_size;  // sizeof(PluginManifest) in the plugin
  std::uint32_t entry_size;     // sizeof(PluginEntry)
  std::uint32_t schema_size;    // sizeof(ConfigSchema)
  std::uint32_t cxx11_abi;      // _GLIBCXX_USE_CXX11_ABI
  const char* compiler;         // __VERSION__, for messages
};

inline constexpr BcpoPluginAbi current_plugin_abi() {
  return BcpoPluginAbi {
    kPluginApiVersion, static_cast<std::uint32_t>(sizeof(PluginManifest)),
        static_cast<std::uint32_t>(sizeof(PluginEntry)),
        static_cast<std::uint32_t>(sizeof(ConfigSchema)),
#if defined(_GLIBCXX_USE_CXX11_ABI)
        static_cast<std::uint32_t>(_GLIBCXX_USE_CXX11_ABI),
#else
        0u,
#endif
        __VERSION__
  };
}

inline constexpr const char* kPluginAbiSymbol = "bcpo_plugin_abi";
inline constexpr const char* kPluginManifestSymbol = "bcpo_plugin_manifest";

}  // namespace bcpo

#define BCPO_PLUGIN_EXPORT __attribute__((visibility("default")))

// Exports the two entry points of a plugin library. `manifest_function` is called once, after
// the registry has checked the ABI record.
#define BCPO_PLUGIN(manifest_function)                                                    \
  extern "C" BCPO_PLUGIN_EXPORT const ::bcpo::BcpoPluginAbi* bcpo_plugin_abi() noexcept { \
    static constexpr ::bcpo::BcpoPluginAbi abi = ::bcpo::current_plugin_abi();            \
    return &abi;                                                                          \
  }                                                                                       \
  extern "C" BCPO_PLUGIN_EXPORT const ::bcpo::PluginManifest* bcpo_plugin_manifest() {    \
    static const ::bcpo::PluginManifest bcpo_manifest_ = manifest_function();             \
    return &bcpo_manifest_;                                                               \
  }
