// bcpo train [CONFIG] [key=value ...] [--out DIR] [--overwrite] [--quiet]
#include <fmt/core.h>

#include "bcpo/trainer.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

const RegisterCommand command{
    "train", "Train an agent from a config (the embedded default when none is given)",
    [](CLI::App& app) -> Action {
      auto file = std::make_shared<std::string>();
      auto overrides = std::make_shared<std::vector<std::string>>();
      auto out = std::make_shared<std::string>();
      auto overwrite = std::make_shared<bool>(false);
      auto quiet = std::make_shared<bool>(false);
      app.add_option("config", *file, "Config file (YAML)");
      app.add_option("overrides", *overrides, "Dotted overrides such as agent.lr=1e-3");
      app.add_option("--out", *out, "Run folder (default runs/<name>/seed<seed>)");
      app.add_flag("--overwrite", *overwrite, "Replace a run already in the folder");
      app.add_flag("--quiet", *quiet, "No progress lines");
      return [=]() -> int {
        std::vector<std::string> all = *overrides;
        std::optional<std::filesystem::path> path;
        if (!file->empty() && file->find('=') != std::string::npos) {
          all.insert(all.begin(), *file);
        } else if (!file->empty()) {
          path = *file;
        }
        ConfigNode root = load_run_config(path, all);
        const Registry registry(Registry::default_search_path(config_plugin_path(root)));
        RunComponents run = resolve_run(root, registry);
        TrainOptions::from_config(root);  // cross-key checks before anything is written
        const auto dir = prepare_run_dir(
            root, out->empty() ? std::nullopt : std::optional<std::filesystem::path>(*out),
            *overwrite);
        std::function<void(const std::string&)> log;
        if (!*quiet)
          log = [](const std::string& line) { fmt::print(stderr, "{}\n", line); };
        Trainer trainer(root, run, dir, log, &registry);
        const TrainSummary summary = trainer.run();
        fmt::print("run folder: {}\nfinal_eval_return: {:.2f}\nwall_seconds: {:.1f}\n",
                   dir.string(), summary.evaluations.back().mean(), summary.wall_seconds);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
