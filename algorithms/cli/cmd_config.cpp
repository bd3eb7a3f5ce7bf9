// bcpo config check [CONFIG] [key=value ...]: validate a config and print it resolved.
#include <fmt/core.h>

#include "bcpo/run_config.hpp"
#include "bcpo/trainer.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

const RegisterCommand command{
    "config", "Inspect configs", [](CLI::App& app) -> Action {
      app.require_subcommand(1);
      CLI::App* check = app.add_subcommand(
          "check",
          "Validate a config (the embedded default when none is given) with its overrides, "
          "building every plugin it names, and print the resolved YAML");
      auto file = std::make_shared<std::string>();
      auto overrides = std::make_shared<std::vector<std::string>>();
      check->add_option("config", *file, "Config file (YAML)")->check(config_file_name());
      check->add_option("overrides", *overrides, "Dotted overrides such as agent.lr=1e-3");
      return [=]() -> int {
        // A first positional containing '=' is an override of the embedded default.
        std::vector<std::string> all = *overrides;
        std::optional<std::filesystem::path> path;
        if (!file->empty() && file->find('=') != std::string::npos) {
          all.insert(all.begin(), *file);
        } else if (!file->empty()) {
          path = *file;
        }
        ConfigNode root = load_run_config(path, all);
        const Registry registry(Registry::default_search_path(config_plugin_path(root)));
        const RunComponents run = resolve_run(root, registry);
        validate_run(root, run);  // every check `bcpo train` makes
        fmt::print("{}", to_yaml(root));
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
