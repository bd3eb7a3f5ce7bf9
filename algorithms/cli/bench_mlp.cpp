// bcpo bench mlp|gemm|cores: the neural-network core and its kernel against plain Eigen GEMMs,
// and what moving data between a run's two threads costs.
#include <fmt/format.h>
#include <unistd.h>

#include "bcpo/error.hpp"
#include "bench_output.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

const RegisterBench mlp_bench{
    "mlp", "MLP forward+backward+Adam vs plain GEMMs of the same shapes (one thread)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<bench::MlpBenchOptions>();
      auto hidden = std::make_shared<std::string>("256,256");
      auto json = std::make_shared<bool>(false);
      app.add_option("--in", o->input_dim, "Input size")->check(positive());
      app.add_option("--hidden", *hidden, "Hidden widths, comma-separated")->check(hidden_widths());
      app.add_option("--out", o->output_dim, "Output size")->check(positive());
      app.add_option("--batch", o->batch, "Batch size")->check(positive());
      app.add_option("--iterations", o->iterations, "Iterations per repeat")->check(positive());
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(positive());
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        std::string unused;
        o->hidden = parse_hidden_widths(*hidden, &unused);  // checked at parse time
        print_figures(bench::mlp_bench(*o), *json);
        return 0;
      };
    }};

const RegisterBench gemm_bench{
    "gemm", "A dense layer's three float products: the layers' kernel vs Eigen (one thread)",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<bench::GemmBenchOptions>();
      auto n = std::make_shared<int>(0);
      auto json = std::make_shared<bool>(false);
      app.add_option("--rows", o->rows, "Layer outputs (rows of W)")->check(positive());
      app.add_option("--depth", o->depth, "Layer inputs (columns of W)")->check(positive());
      app.add_option("--cols", o->cols, "Batch (columns of x)")->check(positive());
      app.add_option("--n", *n, "All three sizes at once (square products)")->check(positive());
      app.add_option("--iterations", o->iterations, "Iterations per repeat")->check(positive());
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(positive());
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        if (*n > 0)
          o->rows = o->depth = o->cols = *n;
        // Six float matrices (W, x, the output gradient, y and both gradients): sizes that
        // cannot fit are refused before the first allocation, with the options that made them.
        const double r = o->rows, d = o->depth, c = o->cols;
        const double gib = 4.0 * 2.0 * (r * d + d * c + r * c) / (1024.0 * 1024.0 * 1024.0);
        const double memory_gib = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) *
                                  static_cast<double>(::sysconf(_SC_PAGESIZE)) /
                                  (1024.0 * 1024.0 * 1024.0);
        if (memory_gib > 0 && gib > memory_gib) {
          throw Error(
              fmt::format("bench gemm: --rows {} --depth {} --cols {} need {:.3g} GiB of "
                          "matrices, more than this machine's {:.1f} GiB of memory",
                          o->rows, o->depth, o->cols, gib, memory_gib));
        }
        print_figures(bench::gemm_bench(*o), *json);
        return 0;
      };
    }};

const RegisterBench cores_bench{
    "cores",
    "What moving data between a run's two threads costs: reads of the other core's writes, "
    "writes of lines it read, a pool run",
    [](CLI::App& app) -> Action {
      auto o = std::make_shared<bench::CoresBenchOptions>();
      auto json = std::make_shared<bool>(false);
      app.add_option("--kilobytes", o->kilobytes, "Size of the buffer moved")
          ->check(CLI::Range(4, 1 << 20));
      app.add_option("--piece-microseconds", o->piece_microseconds,
                     "Length of the first piece of the timed pool runs")
          ->check(CLI::Range(0.0, 10000.0));
      app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")
          ->check(positive());
      app.add_flag("--json", *json, "Print JSON");
      return [=] {
        print_figures(bench::cores_bench(*o), *json);
        return 0;
      };
    }};

}  // namespace
}  // namespace bcpo::cli
