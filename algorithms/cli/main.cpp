// The `bcpo` program: subcommands register themselves (see command.hpp).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <new>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/version.hpp"
#include "command.hpp"

namespace bcpo::cli {
std::vector<CommandSpec>& registered_commands() {
  static std::vector<CommandSpec> commands;
  return commands;
}
std::vector<CommandSpec>& registered_benches() {
  static std::vector<CommandSpec> benches;
  return benches;
}
}  // namespace bcpo::cli

int main(int argc, char** argv) {
  CLI::App app{"bcpo: Bottlenecked Contextual Policy Optimization and contextual RL baselines"};
  app.set_version_flag("--version", std::string("bcpo ") + bcpo::kVersion + " (plugin API " +
                                        std::to_string(bcpo::kPluginApiVersion) + ")");
  app.require_subcommand(1);
  std::map<CLI::App*, bcpo::cli::Action> actions;
  for (const auto& spec : bcpo::cli::registered_commands()) {
    CLI::App* command = app.add_subcommand(spec.name, spec.description);
    actions[command] = spec.setup(*command);
  }
  // An unknown first word: name it and list the commands (CLI11 would only say that a subcommand
  // is required).
  if (argc > 1) {
    const std::string first = argv[1];
    std::vector<std::string> names;
    for (const auto& spec : bcpo::cli::registered_commands())
      names.push_back(spec.name);
    const bool known = std::find(names.begin(), names.end(), first) != names.end() ||
                       first == "-h" || first == "--help" || first == "--version";
    if (!known) {
      const std::string guess = bcpo::closest_match(first, names);
      fmt::print(stderr, "bcpo: unknown {} '{}'{}; commands: {} (bcpo --help)\n",
                 first.rfind('-', 0) == 0 ? "option" : "command", first,
                 guess.empty() ? "" : "; did you mean '" + guess + "'?",
                 fmt::format("{}", fmt::join(names, ", ")));
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    // CLI11 answers --help and --version with code 0; a usage error becomes 2.
    return code == 0 ? 0 : 2;
  }
  try {
    for (auto& [command, action] : actions) {
      if (command->parsed())
        return action();
    }
  } catch (const bcpo::Error& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    // Where no check foresaw it (the trainer names its own phase and keys): the sizes given
    // on the command line or in the config are the likely cause.
    fmt::print(stderr,
               "error: out of memory: the sizes given (options, or the config's sizes and "
               "counts) need more memory than this machine has; lower them\n");
    return 1;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: unexpected failure: {}\n", e.what());
    return 1;
  }
  return 2;
}
