#include "bcpo/plugin.hpp"

namespace bcpo {

const char* to_string(PluginKind kind) {
  switch (kind) {
    case PluginKind::env_backend:
      return "env backend";
    case PluginKind::agent:
      return "agent";
    case PluginKind::encoder:
      return "encoder";
    case PluginKind::context_sampler:
      return "context sampler";
    case PluginKind::renderer:
      return "renderer";
  }
  return "unknown kind";
}

const char* plural(PluginKind kind) {
  switch (kind) {
    case PluginKind::env_backend:
      return "env backends";
    case PluginKind::agent:
      return "agents";
    case PluginKind::encoder:
      return "encoders";
    case PluginKind::context_sampler:
      return "context samplers";
    case PluginKind::renderer:
      return "renderers";
  }
  return "unknown kinds";
}

namespace {
PluginEntry make_entry(std::string name, PluginKind kind, std::string version,
                       std::string description, ConfigSchema schema, AnyFactory factory) {
  return PluginEntry{std::move(name),    kind,
                     std::move(version), std::move(description),
                     std::move(schema),  std::move(factory)};
}
}  // namespace

PluginEntry env_backend_plugin(std::string name, std::string version, std::string description,
                               ConfigSchema schema, EnvFactory factory) {
  return make_entry(std::move(name), PluginKind::env_backend, std::move(version),
                    std::move(description), std::move(schema), std::move(factory));
}
PluginEntry env_backend_plugin(std::string name, std::string version, std::string description,
                               ConfigSchema schema, SimpleEnvFactory factory) {
  EnvFactory adapted;
  if (factory) {
    adapted = [make = std::move(factory)](const ConfigSection& env, const EnvArgs&) {
      return make(env);
    };
  }
  return env_backend_plugin(std::move(name), std::move(version), std::move(description),
                            std::move(schema), std::move(adapted));
}
PluginEntry agent_plugin(std::string name, std::string version, std::string description,
                         ConfigSchema schema, AgentFactory factory) {
  return make_entry(std::move(name), PluginKind::agent, std::move(version), std::move(description),
                    std::move(schema), std::move(factory));
}
PluginEntry encoder_plugin(std::string name, std::string version, std::string description,
                           ConfigSchema schema, EncoderFactory factory) {
  return make_entry(std::move(name), PluginKind::encoder, std::move(version),
                    std::move(description), std::move(schema), std::move(factory));
}
PluginEntry context_sampler_plugin(std::string name, std::string version, std::string description,
                                   ConfigSchema schema, SamplerFactory factory) {
  return make_entry(std::move(name), PluginKind::context_sampler, std::move(version),
                    std::move(description), std::move(schema), std::move(factory));
}

PluginEntry renderer_plugin(std::string name, std::string version, std::string description,
                            ConfigSchema schema, RendererFactory factory) {
  return make_entry(std::move(name), PluginKind::renderer, std::move(version),
                    std::move(description), std::move(schema), std::move(factory));
}

}  // namespace bcpo
