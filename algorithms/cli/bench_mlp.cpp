// bcpo bench mlp|gemm: the neural-network core against plain Eigen GEMMs.
#include <sstream>

#include "bcpo/error.hpp"
#include "bench_output.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

std::vector<int> parse_widths(const std::string& text) {
  std::vector<int> out;
  std::stringstream parts(text);
  for (std::string item; std::getline(parts, item, ',');) {
    try {
      const int w = std::stoi(item);
      if (w < 1)
        throw std::invalid_argument("");
      out.push_back(w);
    } catch (const std::exception&) {
      throw Error("--hidden: '" + item + "' is not a positive width (expected e.g. 256,256)");
    }
  }
  return out;
}

const RegisterBench mlp_bench{
    "mlp", "MLP forward+backward+Adam vs plain GEMMs of the same shapes (one thread)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<bench::MlpBenchOptions>();
      auto hidden = std::make_shared<std::string>("256,256");
      auto json = std::make_shared<bool>(false);
      app.add_option("--in", o->input_dim, "Input size")->check(CLI::PositiveNumber);
      app.add_option("--hidden", *hidden, "Hidden widths, comma-separated");
      app.add_option("--out", o->output_dim, "Output size")->check(CLI::PositiveNumber);
      app.add_option("--batch", o->batch, "Batch size")->check(CLI::PositiveNumber);
      app.add_option("--iterations", o->iterations, "Iterations per repeat")
          ->check(CLI::PositiveNumber);
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(CLI::PositiveNumber);
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        o->hidden = parse_widths(*hidden);
        print_figures(bench::mlp_bench(*o), *json);
        return 0;
      };
    }};

const RegisterBench gemm_bench{
    "gemm", "One square float GEMM (one thread)", [](CLI::App& app) -> Action {
      auto n = std::make_shared<int>(256);
      auto iterations = std::make_shared<int>(200);
      auto repeats = std::make_shared<int>(7);
      auto json = std::make_shared<bool>(false);
      app.add_option("--n", *n, "Matrix size")->check(CLI::PositiveNumber);
      app.add_option("--iterations", *iterations, "Iterations per repeat")
          ->check(CLI::PositiveNumber);
      app.add_option("--repeats", *repeats, "Repeats")->check(CLI::PositiveNumber);
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        print_figures(bench::gemm_bench(*n, *iterations, *repeats), *json);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
