#include "output.hpp"

#include "command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>

#include "bcpo/error.hpp"
#include "bcpo/run_model.hpp"

namespace bcpo::cli {

std::string format_return(double x) {
  return std::isfinite(x) ? fmt::format("{:.2f}", x) : std::string("n/a");
}

void print_grid_table(const ContextSpace& space, const GridSummary& summary) {
  std::vector<std::size_t> widths;
  std::string header;
  for (const ContextFeature& f : space.features()) {
    widths.push_back(std::max<std::size_t>(f.name.size(), 9));
    header += fmt::format("{:>{}}  ", f.name, widths.back());
  }
  // The returns column: "mean ± std", right-aligned on the "±".
  std::vector<std::string> means, stds;
  std::size_t mean_width = 6, std_width = 3;
  for (const GridResult& r : summary.points) {
    means.push_back(format_return(r.mean()));
    stds.push_back(format_return(r.stddev()));
    mean_width = std::max(mean_width, means.back().size());
    std_width = std::max(std_width, stds.back().size());
  }
  header += fmt::format("{:<4}  {:>{}}   {:>{}}", "set", "return", mean_width, "std", std_width);
  fmt::print("{}\n", header);
  for (std::size_t i = 0; i < summary.points.size(); ++i) {
    const GridResult& r = summary.points[i];
    std::string line;
    for (std::size_t f = 0; f < space.size(); ++f)
      line += fmt::format("{:>{}}  ",
                          space[f].categorical() ? space[f].value_text(r.point.context.values[f])
                                                 : fmt::format("{:.6g}", r.point.context.values[f]),
                          widths[f]);
    line += fmt::format("{:<4}  {:>{}} \u00b1 {:>{}}", r.point.in_train ? "in" : "ood", means[i],
                        mean_width, stds[i], std_width);
    fmt::print("{}\n", line);
  }
}

void add_grid_run_options(CLI::App& app, GridRunOptions& o) {
  app.add_option("run_dir", o.run_dir, "Run folder of a finished `bcpo train`")->required();
  app.add_option("--grid", o.grid,
                 "in, ood, extreme (9 points of each feature's range) or A:B:STEP (scale "
                 "factors of each feature's default)")
      ->capture_default_str();
  app.add_option("--episodes", o.episodes, "Episodes per grid point")->capture_default_str();
  app.add_option("--seed", o.seed, "Seed of the episodes' resets")
      ->check(seed_value())
      ->capture_default_str();
  app.add_option("--snapshot", o.snapshot,
                 "Use the model snapshot of this step (train.snapshot_every) instead of model/; "
                 "the outputs go to RUN_DIR/snapshots/step_<S>/")
      ->check(non_negative());
}

std::filesystem::path output_folder(const GridRunOptions& o) {
  const std::filesystem::path dir(o.run_dir);
  return o.snapshot ? snapshot_folder(dir, *o.snapshot) : dir;
}

std::vector<std::pair<std::string, double>> parse_context_assignments(
    const std::vector<std::string>& items) {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw Error("'" + item +
                  "' is not a context assignment (expected feature=value, e.g. "
                  "kappa=1.5)");
    }
    const std::string name = item.substr(0, eq);
    const std::string text = item.substr(eq + 1);
    std::size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != text.size())
      throw Error("context feature '" + name + "': '" + text + "' is not a number");
    for (const auto& [given, first] : out) {
      if (given == name) {
        throw Error("context feature '" + name + "' is given twice (" + name + "=" +
                    fmt::format("{}", first) + " and " + item + "); give it once");
      }
    }
    out.emplace_back(name, value);
  }
  return out;
}

ConfigNode task_env_section(const std::string& task, const std::string& backend) {
  const Location where{"command line", 0, 0};
  ConfigNode node = ConfigNode::map(where);
  node.set("backend", ConfigNode::scalar(backend, where), where);
  node.set("task", ConfigNode::scalar(task, where), where);
  return node;
}

}  // namespace bcpo::cli
