#pragma once
// Output helpers shared by the subcommands: JSON strings and the grid-evaluation table.
#include <string>
#include <string_view>

#include "bcpo/context.hpp"
#include "bcpo/evaluation.hpp"

namespace bcpo::cli {

// A return with 2 decimals, "n/a" when not finite.
std::string format_return(double x);
// The table of a grid evaluation: the context values, in/ood, mean ± std of the return.
void print_grid_table(const ContextSpace& space, const GridSummary& summary);

std::string json_string(std::string_view text);

}  // namespace bcpo::cli
