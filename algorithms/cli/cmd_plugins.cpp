// bcpo plugins [--json] [--keys] [--plugin-path DIR]...: what the registry finds.
#include <fmt/core.h>

#include "bcpo/registry.hpp"
#include "command.hpp"
#include "output.hpp"

namespace bcpo::cli {
namespace {

const char* type_name(ParamType t) {
  switch (t) {
    case ParamType::boolean:
      return "bool";
    case ParamType::integer:
      return "int";
    case ParamType::number:
      return "number";
    case ParamType::string:
      return "string";
    case ParamType::integer_list:
      return "[int]";
    case ParamType::number_list:
      return "[number]";
    case ParamType::string_list:
      return "[string]";
    case ParamType::mapping:
      return "map";
  }
  return "?";
}

std::string default_text(const ParamSpec& p) {
  if (p.required)
    return "(required)";
  if (!p.default_value)
    return "(optional)";
  std::string text = to_yaml(*p.default_value);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
    text.pop_back();
  return text;
}

void print_json(const Registry& registry) {
  fmt::print("[");
  bool first = true;
  for (const auto& r : registry.plugins()) {
    fmt::print(
        "{}\n  {{\"name\": {}, \"kind\": {}, \"version\": {}, \"description\": {}, "
        "\"library\": {}, \"config_keys\": [",
        first ? "" : ",", json_string(r.entry.name), json_string(to_string(r.entry.kind)),
        json_string(r.entry.version), json_string(r.entry.description),
        json_string(r.library_path.string()));
    bool first_key = true;
    for (const auto& p : r.entry.schema.params()) {
      fmt::print(
          "{}{{\"key\": {}, \"type\": {}, \"default\": {}, \"expects\": {}, "
          "\"description\": {}}}",
          first_key ? "" : ", ", json_string(p.key), json_string(type_name(p.type)),
          json_string(default_text(p)), json_string(p.expectation()), json_string(p.description));
      first_key = false;
    }
    fmt::print("]");
    if (const auto& other = r.entry.schema.other_keys())
      fmt::print(", \"other_keys\": {}", json_string(*other));
    fmt::print("}}");
    first = false;
  }
  fmt::print("\n]\n");
}

void print_table(const Registry& registry, bool keys) {
  for (auto kind : {PluginKind::env_backend, PluginKind::agent, PluginKind::encoder,
                    PluginKind::context_sampler, PluginKind::renderer}) {
    const auto records = registry.plugins(kind);
    fmt::print("{} ({}):\n", plural(kind), records.size());
    for (const PluginRecord* r : records) {
      fmt::print("  {:<12} {:<8} {}\n  {:<12} {:<8} {}\n", r->entry.name, r->entry.version,
                 r->entry.description, "", "", r->library_path.string());
      if (keys) {
        for (const auto& p : r->entry.schema.params()) {
          // Bounds and choices, which only an error message showed before.
          const bool constrained = !p.choices.empty() || p.min || p.max || p.min_items;
          fmt::print("      {:<22} {:<9} {:<14} {}{}\n", p.key, type_name(p.type), default_text(p),
                     p.description, constrained ? " [" + p.expectation() + "]" : "");
        }
        if (const auto& other = r->entry.schema.other_keys())
          fmt::print("      {:<22} {:<9} {:<14} {}\n", "(other keys)", "", "", *other);
      }
    }
  }
  for (const auto& r : registry.shadowed()) {
    fmt::print("shadowed: {} '{}' in {} (an earlier folder provides it)\n", to_string(r.entry.kind),
               r.entry.name, r.library_path.string());
  }
  fmt::print("searched:");
  for (const auto& d : registry.search_path())
    fmt::print(" {} ({})", d.path.string(), d.origin);
  fmt::print("\n");
}

const RegisterCommand command{
    "plugins", "List the plugins found on the plugin search path", [](CLI::App& app) -> Action {
      auto json = std::make_shared<bool>(false);
      auto keys = std::make_shared<bool>(false);
      auto extra = std::make_shared<std::vector<std::string>>();
      app.add_flag("--json", *json, "Print JSON instead of a table");
      app.add_flag("--keys", *keys, "Also list each plugin's config keys");
      app.add_option("--plugin-path", *extra, "Search this folder first (repeatable)");
      return [=] {
        std::vector<std::filesystem::path> first(extra->begin(), extra->end());
        auto dirs = Registry::default_search_path();
        std::vector<SearchDir> search;
        for (const auto& d : first)
          search.push_back({d, "--plugin-path"});
        search.insert(search.end(), dirs.begin(), dirs.end());
        const Registry registry(search);
        if (*json) {
          print_json(registry);
        } else {
          print_table(registry, *keys);
        }
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
