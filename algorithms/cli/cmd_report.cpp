// bcpo report GRID_DIR... [--out DIR] [--by KEYS] [--metric M ...]: per group of runs (default:
// per grid cell), the median, interquartile mean and mean of each metric with 95% stratified
// bootstrap confidence intervals (2000 resamples, fixed seed), written to GRID_DIR/report.md and
// report.csv, and its figures (bcpo plot --groups) to GRID_DIR/figures. Several grid folders
// (more seeds of the same cells run as another grid) pool their runs by cell into --out. Runs
// that failed or have not finished are listed, never averaged in.
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bcpo/error.hpp"
#include "bcpo/grid.hpp"
#include "bcpo/io.hpp"
#include "bcpo/process.hpp"
#include "bcpo/report.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

namespace fs = std::filesystem;

struct ReportArgs {
  std::vector<std::string> dirs;
  std::string out;  // where the report goes; the grid folder when there is one
  std::vector<std::string> by;
  std::vector<std::string> metrics{"final_eval_return", "in_dist_return", "ood_return",
                                   "steps_to_80", "wall_seconds"};
  bool metrics_given = false;  // --metric named them (the defaults may be absent: no grid eval)
  int resamples = 2000;
  std::uint64_t seed = 0;
  bool figures = true;
};

// Draws the figures of the groups with `bcpo plot --groups` (this program, another process: the
// plotting script is python). Returns the report's section about them.
std::string draw_figures(const fs::path& dir, const std::vector<std::string>& group_order,
                         const std::map<std::string, std::vector<fs::path>>& done_runs) {
  const fs::path figures = dir / "figures";
  std::string json = "{\"groups\": [";
  bool first = true;
  for (const auto& group : group_order) {
    const auto it = done_runs.find(group);
    if (it == done_runs.end() || it->second.empty())
      continue;
    json += fmt::format("{}\n  {{\"label\": {}, \"runs\": [", first ? "" : ",", json_string(group));
    for (std::size_t i = 0; i < it->second.size(); ++i)
      json += (i ? ", " : "") + json_string(it->second[i].string());
    json += "]}";
    first = false;
  }
  json += "\n]}\n";
  if (first)
    return "\n## Figures\n\nNone: no run has finished.\n";
  std::error_code ec;
  fs::create_directories(figures, ec);
  const fs::path groups_file = figures / "groups.json";
  write_file_atomically(groups_file, json);
  const ProcessResult r = run_process({this_program().string(), "plot", "--groups",
                                       groups_file.string(), "--out", figures.string()});
  std::string section = "\n## Figures\n\n";
  if (r.exit_code != 0) {
    std::string why = r.errors.empty() ? r.output : r.errors;
    while (!why.empty() && why.back() == '\n')
      why.pop_back();
    fmt::print(stderr, "report: figures not drawn (bcpo plot exit {}): {}\n", r.exit_code, why);
    return section + fmt::format("Not drawn (`bcpo plot` exit {}: {}).\n", r.exit_code, why);
  }
  std::stringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) {
    const fs::path png(line);
    if (png.extension() == ".png" && fs::exists(png, ec)) {
      section +=
          fmt::format("- [{}](figures/{})\n", png.filename().string(), png.filename().string());
    } else if (line.rfind("plot: ", 0) == 0) {
      section += "- " + line.substr(6) + "\n";  // a figure the runs have no data for
    }
  }
  return section;
}

// The value a run has for a grouping key: the config's file stem, a zip group's row (its label),
// or an axis's value.
std::string key_value(const GridRun& run, const std::string& key) {
  if (key == "config")
    return run.config.stem().string();
  for (const auto& [group, row] : run.zip_rows) {
    if (group == key)
      return row;
  }
  for (const auto& o : run.overrides) {
    if (o.size() > key.size() && o.compare(0, key.size(), key) == 0 && o[key.size()] == '=')
      return o.substr(key.size() + 1);
  }
  return "";
}

std::string number(double x) {
  if (!std::isfinite(x))
    return "n/a";
  return std::abs(x) >= 1000 ? fmt::format("{:.0f}", x) : fmt::format("{:.4g}", x);
}

// What a report reads of its grids: their runs, and the keys it may group them by.
struct ReportRuns {
  std::string name;                    // the grids' names, joined
  std::vector<std::string> axis_keys;  // the axes and zip groups every grid has
  std::vector<std::string> zip_names;
  std::vector<GridRun> runs;
};

// The grids' runs as one list: a cell's runs pool across grids when they ran the same config
// with the same overrides, and no run (cell and seed) may come twice.
ReportRuns collect_runs(const std::vector<Grid>& grids) {
  ReportRuns out{.name = grids.front().name,
                 .axis_keys = grids.front().axis_keys,
                 .zip_names = grids.front().zip_names,
                 .runs = {}};
  const auto keep_shared = [](std::vector<std::string>& keys, const std::vector<std::string>& of) {
    std::erase_if(
        keys, [&](const std::string& k) { return std::find(of.begin(), of.end(), k) == of.end(); });
  };
  std::map<std::string, const GridRun*> cell_example;
  std::map<std::pair<std::string, std::int64_t>, fs::path> seen;
  for (std::size_t i = 0; i < grids.size(); ++i) {
    const Grid& g = grids[i];
    if (i > 0) {
      out.name += ", " + g.name;
      keep_shared(out.axis_keys, g.axis_keys);
      keep_shared(out.zip_names, g.zip_names);
    }
    for (const GridRun& run : g.runs) {
      const auto [example, first] = cell_example.emplace(run.cell, &run);
      if (!first &&
          (example->second->config != run.config || example->second->overrides != run.overrides)) {
        throw Error(fmt::format(
            "report: cell {} differs between {} and {} (config {} with [{}] against {} with "
            "[{}]): a cell's runs pool only when they ran the same config and overrides",
            run.cell, example->second->folder.parent_path().parent_path().string(),
            run.folder.parent_path().parent_path().string(), example->second->config.string(),
            fmt::join(example->second->overrides, " "), run.config.string(),
            fmt::join(run.overrides, " ")));
      }
      const auto [where, fresh] = seen.emplace(std::make_pair(run.cell, run.seed), run.folder);
      if (!fresh) {
        throw Error(
            fmt::format("report: {} seed {} is in two of the grids ({} and {}); a run "
                        "counts once",
                        run.cell, run.seed, where->second.string(), run.folder.string()));
      }
      out.runs.push_back(run);
    }
  }
  return out;
}

int report(const ReportArgs& a) {
  if (a.dirs.size() > 1 && a.out.empty()) {
    throw Error(
        fmt::format("report: {} grid folders: --out DIR names the folder for report.md, "
                    "report.csv and the figures",
                    a.dirs.size()));
  }
  std::vector<Grid> grids;
  for (const auto& d : a.dirs)
    grids.push_back(read_grid_json(d));
  const ReportRuns grid = collect_runs(grids);
  const fs::path dir(a.out.empty() ? a.dirs.front() : a.out);
  std::vector<std::string> by = a.by;
  if (by.empty()) {
    by.push_back("config");
    by.insert(by.end(), grid.axis_keys.begin(), grid.axis_keys.end());
  }
  const auto listed = [](const std::vector<std::string>& list, const std::string& k) {
    return std::find(list.begin(), list.end(), k) != list.end();
  };
  for (const auto& k : by) {
    if (k != "config" && !listed(grid.axis_keys, k) && !listed(grid.zip_names, k)) {
      std::string known = "config";
      for (const auto& axis : grid.axis_keys)
        known += ", " + axis;
      for (const auto& zip : grid.zip_names)
        known += ", " + zip + " (zip group)";
      throw Error(
          fmt::format("--by {}: not an axis or zip group of {}; its keys: {}{}", k,
                      a.dirs.size() == 1 ? "the grid" : "every grid", known,
                      grid.zip_names.empty() && k.find('.') == std::string::npos
                          ? ". (A table written before zip groups were recorded lists none: "
                            "`bcpo grid GRID_FILE --table-only` rewrites it and runs nothing.)"
                          : ""));
    }
  }

  // group -> stratum (cell) -> metric -> values
  std::map<std::string, std::map<std::string, std::map<std::string, std::vector<double>>>> data;
  std::map<std::string, int> runs_in_group;
  std::vector<std::string> group_order;
  std::vector<std::string> excluded;
  std::set<std::string> missing_metric;
  std::set<std::string> metrics_of_runs;  // every metric some finished run has
  std::map<std::string, std::vector<fs::path>> done_runs;
  for (const GridRun& run : grid.runs) {
    std::string group;
    for (const auto& k : by)
      group += (group.empty() ? "" : ", ") + (k == "config" ? "" : k + "=") + key_value(run, k);
    if (!runs_in_group.count(group)) {
      group_order.push_back(group);
      runs_in_group[group] = 0;
    }
    const RunStatus s = run_status(run);
    if (s.state != RunState::done) {
      excluded.push_back(
          fmt::format("{} ({}{})", run.folder.string(), to_string(s.state),
                      s.damaged_summary ? std::string(": its summary.json is empty or damaged")
                      : s.state == RunState::failed ? fmt::format(", exit {}", s.exit_code)
                                                    : std::string()));
      continue;
    }
    ++runs_in_group[group];
    done_runs[group].push_back(run.folder);
    const auto metrics = read_run_metrics(run.folder, a.metrics);
    for (const auto& [name, value] : metrics)
      metrics_of_runs.insert(name);
    for (const auto& m : a.metrics) {
      const auto it = metrics.find(m);
      if (it == metrics.end()) {
        missing_metric.insert(m);
        continue;
      }
      data[group][run.cell][m].push_back(it->second);
    }
  }
  // A metric no finished run has is a typo (or a step not yet run, such as bcpo embed): say so
  // rather than write a report of empty rows over the last one.
  if (a.metrics_given && !metrics_of_runs.empty()) {
    for (const auto& m : a.metrics) {
      if (metrics_of_runs.count(m) == 0) {
        throw Error(fmt::format(
            "--metric {}: no finished run of the grid has it; they have: {} (evaluations and "
            "embeddings appear once bcpo eval / bcpo embed ran)",
            m, fmt::join(metrics_of_runs, ", ")));
      }
    }
  }

  std::string csv =
      "group,metric,runs,median,median_low,median_high,iqm,iqm_low,iqm_high,mean,"
      "mean_low,mean_high\n";
  std::string md = fmt::format("# Report: grid{} {}\n\n", a.dirs.size() > 1 ? "s" : "", grid.name);
  md += fmt::format(
      "`bcpo report {}{}{}`: {} runs in {} groups (by {}); each value with its 95% stratified "
      "bootstrap confidence interval ({} resamples, seed {}; runs resampled within each grid "
      "cell).\n",
      fmt::join(a.dirs, " "), a.out.empty() ? "" : " --out " + a.out,
      a.by.empty() ? "" : fmt::format(" --by {}", fmt::join(a.by, ",")), grid.runs.size(),
      group_order.size(), fmt::format("{}", fmt::join(by, ", ")), a.resamples, a.seed);
  // One table first: the median [95% CI] of every metric per group (runs: the most any metric
  // had); then a section per metric with the three statistics.
  std::map<std::string, std::map<std::string, std::string>> medians;  // group -> metric -> cell
  std::map<std::string, std::size_t> group_runs;
  std::string sections;
  for (const auto& m : a.metrics) {
    sections += fmt::format(
        "\n## {}\n\n| group | runs | median [95% CI] | IQM [95% CI] | mean [95% CI] |\n"
        "|---|---|---|---|---|\n",
        m);
    for (const auto& group : group_order) {
      std::vector<std::vector<double>> strata;
      std::vector<double> pooled;
      if (data.count(group)) {
        for (const auto& [cell, metrics] : data.at(group)) {
          const auto it = metrics.find(m);
          if (it == metrics.end())
            continue;
          strata.push_back(it->second);
          pooled.insert(pooled.end(), it->second.begin(), it->second.end());
        }
      }
      std::string row = fmt::format("| {} | {} |", group, pooled.size());
      std::string line = fmt::format("\"{}\",{},{}", group, m, pooled.size());
      for (Statistic st : {Statistic::median, Statistic::iqm, Statistic::mean}) {
        const double value = statistic(st, pooled);
        const Interval ci = stratified_bootstrap(strata, st, a.resamples, a.seed);
        const std::string cell =
            fmt::format("{} [{}, {}]", number(value), number(ci.low), number(ci.high));
        row += " " + cell + " |";
        line += fmt::format(",{:.10g},{:.10g},{:.10g}", value, ci.low, ci.high);
        if (st == Statistic::median)
          medians[group][m] = pooled.empty() ? "n/a" : cell;
      }
      group_runs[group] = std::max(group_runs[group], pooled.size());
      sections += row + "\n";
      csv += line + "\n";
    }
  }
  md += "\n## Median [95% CI] of each metric\n\n| group | runs |";
  for (const auto& m : a.metrics)
    md += " " + m + " |";
  md += "\n|---|---|";
  for (std::size_t i = 0; i < a.metrics.size(); ++i)
    md += "---|";
  md += "\n";
  for (const auto& group : group_order) {
    md += fmt::format("| {} | {} |", group, group_runs[group]);
    for (const auto& m : a.metrics)
      md += " " + medians[group][m] + " |";
    md += "\n";
  }
  md += sections;
  if (!excluded.empty()) {
    md += fmt::format("\n## Not included ({} runs: failed or not finished)\n\n", excluded.size());
    for (const auto& e : excluded)
      md += "- " + e + "\n";
  }
  if (!missing_metric.empty()) {
    md += fmt::format("\nMetrics some finished runs lack (left out for those runs): {}\n",
                      fmt::format("{}", fmt::join(missing_metric, ", ")));
  }
  std::error_code mkdir_error;  // --out is made once the report is known to be good
  fs::create_directories(dir, mkdir_error);
  if (mkdir_error)
    throw Error(fmt::format("report: --out {}: {}", dir.string(), mkdir_error.message()));
  if (a.figures)
    md += draw_figures(dir, group_order, done_runs);
  write_file_atomically(dir / "report.md", md);
  write_file_atomically(dir / "report.csv", csv);
  fmt::print("{}\nreport: {}\nreport_csv: {}\n", md, (dir / "report.md").string(),
             (dir / "report.csv").string());
  return 0;
}

const RegisterCommand command{
    "report",
    "Statistics of a grid's runs per cell or group: median, IQM and mean with bootstrap CIs "
    "(writes report.md and report.csv)",
    [](CLI::App& app) -> Action {
      auto a = std::make_shared<ReportArgs>();
      app.add_option("grid_dir", a->dirs,
                     "A grid's output folder (with grid.json); several pool their runs by cell "
                     "(more seeds run as another grid), with --out")
          ->required();
      app.add_option("--out", a->out,
                     "The folder for report.md, report.csv and figures/ (default: the grid's "
                     "folder; needed with several)");
      app.add_option(
             "--by", a->by,
             "Group by these keys (config, grid axes and/or zip groups; default: every axis)")
          ->delimiter(',');
      app.add_option("--metric", a->metrics,
                     "Metrics: summary.json keys, steps_to_80, steps_to_return=R (the first "
                     "evaluation step with a mean return >= R; the budget where none), "
                     "<metric>@<backend>[/<grid>] "
                     "from eval_summary.json, or embed_probe_r2.<feature>, "
                     "embed_rank_correlation.<feature>, embed_within_fraction from "
                     "embedding_summary.json")
          ->capture_default_str();
      app.add_option("--resamples", a->resamples, "Bootstrap resamples")
          ->check(positive())
          ->capture_default_str();
      app.add_option("--seed", a->seed, "Bootstrap seed")
          ->check(seed_value())
          ->capture_default_str();
      app.add_flag("!--no-figures", a->figures,
                   "Skip the figures (learning curves, OOD vs context, performance profiles in "
                   "figures/ of the report's folder, drawn by bcpo plot)");
      return [a, &app]() -> int {
        a->metrics_given = app.count("--metric") > 0;
        return report(*a);
      };
    }};

}  // namespace
}  // namespace bcpo::cli
