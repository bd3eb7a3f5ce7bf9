#pragma once
// Small helpers for machine-readable output (JSON) shared by the subcommands.
#include <string>
#include <string_view>

namespace bcpo::cli {

std::string json_string(std::string_view text);

}  // namespace bcpo::cli
