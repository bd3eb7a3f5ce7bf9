#pragma once
// Self-registering subcommands: each cli/cmd_<name>.cpp defines one static RegisterCommand, so
// adding a subcommand touches no other file.
#include <charconv>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace bcpo::cli {

// Runs the parsed command and returns the process exit code.
using Action = std::function<int()>;
// Declares the command's options on its CLI11 app and returns what to run once parsed.
using Setup = std::function<Action(CLI::App& command)>;

// Numeric checks whose messages state the bound ("--batch: must be > 0, got 0"); CLI11's own
// PositiveNumber prints its range up to the largest double.
inline CLI::Validator lower_bound_check(bool strict) {
  return CLI::Validator(
      [strict](std::string& value) -> std::string {
        double x = 0;
        if (!CLI::detail::lexical_cast(value, x))
          return "expected a number, got '" + value + "'";
        const bool ok = strict ? x > 0 : x >= 0;
        return ok ? "" : std::string(strict ? "must be > 0" : "must be >= 0") + ", got " + value;
      },
      strict ? "POSITIVE" : "NON-NEGATIVE");
}
inline CLI::Validator positive() {
  return lower_bound_check(true);
}
inline CLI::Validator non_negative() {
  return lower_bound_check(false);
}

// A seed: decimal digits that fit 64 bits. CLI11 alone saturated 10^26 to 2^64 - 1 and read
// 0x10 as 16, where a config's seed: refuses both.
inline CLI::Validator seed_value() {
  return CLI::Validator(
      [](const std::string& value) -> std::string {
        std::uint64_t seed = 0;
        const char* end = value.data() + value.size();
        const auto [at, error] = std::from_chars(value.data(), end, seed);
        if (value.empty() || error != std::errc() || at != end)
          return "must be a decimal integer in [0, 18446744073709551615], got '" + value + "'";
        return "";
      },
      "SEED");
}

// A config file argument given as '' (an unset shell variable) is refused: left out, the
// command would quietly run the embedded default instead.
inline CLI::Validator config_file_name() {
  return CLI::Validator(
      [](const std::string& value) {
        return value.empty() ? std::string(
                                   "an empty file name; give a config file, or leave the "
                                   "argument out for the embedded default")
                             : "";
      },
      "CONFIG");
}

struct CommandSpec {
  std::string name;
  std::string description;
  Setup setup;
};

std::vector<CommandSpec>& registered_commands();
// Subcommands of `bcpo bench`: each cli/bench_<name>.cpp defines one static RegisterBench.
std::vector<CommandSpec>& registered_benches();

struct RegisterCommand {
  RegisterCommand(std::string name, std::string description, Setup setup) {
    registered_commands().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

struct RegisterBench {
  RegisterBench(std::string name, std::string description, Setup setup) {
    registered_benches().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

}  // namespace bcpo::cli
