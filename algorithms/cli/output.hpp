#pragma once
// Output helpers shared by the subcommands: return formatting and the grid-evaluation table.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcpo/config.hpp"
#include "bcpo/context.hpp"
#include "bcpo/evaluation.hpp"
#include "bcpo/io.hpp"

namespace bcpo::cli {

// What the commands that run a trained model over a context grid (eval, embed) are told.
struct GridRunOptions {
  std::string run_dir;
  std::string grid = "ood";
  int episodes = 10;
  std::uint64_t seed = 0;
  std::optional<std::int64_t> snapshot;  // --snapshot S: the model of step S, outputs beside it
};
// Declares RUN_DIR, --grid, --episodes, --seed and --snapshot (each command checks the counts).
void add_grid_run_options(CLI::App& app, GridRunOptions& o);
// Where the command writes its files: RUN_DIR, or the snapshot's folder.
std::filesystem::path output_folder(const GridRunOptions& o);

// A return with 2 decimals, "n/a" when not finite.
std::string format_return(double x);
// The table of a grid evaluation: the context values, in/ood, mean ± std of the return.
void print_grid_table(const ContextSpace& space, const GridSummary& summary);

// "kappa=1.5" items -> (name, value) pairs; a bcpo::Error naming the item when one is not
// feature=number or a feature is given twice.
std::vector<std::pair<std::string, double>> parse_context_assignments(
    const std::vector<std::string>& items);

// An env section {backend, task} located at "command line", for the commands that build an env
// from their arguments (bcpo env, bcpo bench env, bcpo bench render).
ConfigNode task_env_section(const std::string& task, const std::string& backend);

}  // namespace bcpo::cli
