// bcpo config check [CONFIG] [key=value ...]: validate a config and print it resolved.
#include <fmt/core.h>

#include "bcpo/train_session.hpp"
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
        std::vector<std::string> all = *overrides;
        const auto path = split_config_argument(*file, all);
        const CheckedRun checked = check_run_config(path, all);  // every check `bcpo train` makes
        const ConfigNode& root = checked.root;
        fmt::print("{}", to_yaml(root));
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
