// bcpo bench <name> ...: performance figures as `key: value` lines (or --json). Each benchmark
// is a cli/bench_<name>.cpp registering itself with RegisterBench.
#include "command.hpp"

namespace bcpo::cli {
namespace {

const RegisterCommand command{
    "bench", "Measure performance (medians over repeats)", [](CLI::App& app) -> Action {
      app.require_subcommand(1);
      auto actions = std::make_shared<std::vector<std::pair<CLI::App*, Action>>>();
      for (const auto& spec : registered_benches()) {
        CLI::App* sub = app.add_subcommand(spec.name, spec.description);
        actions->emplace_back(sub, spec.setup(*sub));
      }
      return [=]() -> int {
        for (auto& [sub, action] : *actions) {
          if (sub->parsed())
            return action();
        }
        return 2;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
