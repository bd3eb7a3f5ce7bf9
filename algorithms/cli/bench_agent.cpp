// bcpo bench sac|td3: agent updates per second at given shapes and thread count.
#include "bcpo/parallel.hpp"
#include "bcpo/registry.hpp"
#include "bench_output.hpp"
#include "command.hpp"

namespace bcpo::cli {
namespace {

Setup agent_bench_setup(const std::string& agent) {
  return [agent](CLI::App& app) -> Action {
    auto o = std::make_shared<bench::AgentBenchOptions>();
    o->agent = agent;
    auto json = std::make_shared<bool>(false);
    auto hidden = std::make_shared<std::string>("256,256");
    app.add_option("--obs-dim", o->observation_dim, "Observation size")->check(positive());
    app.add_option("--act-dim", o->action_dim, "Action size")->check(positive());
    app.add_option("--latent-dim", o->latent_dim, "Latent size (z)")->check(non_negative());
    app.add_option("--hidden", *hidden,
                   "Hidden widths of the actor and both critics, comma-separated")
        ->check(hidden_widths());
    app.add_option("--batch", o->batch, "Batch size")->check(positive());
    app.add_option("--updates", o->updates, "Updates measured in all")->check(positive());
    app.add_option("--repeats", o->repeats, "Repeats (the median is reported)")->check(positive());
    app.add_option("--threads", o->threads, "Threads of each update (1 or 2, as train.threads)")
        ->check(CLI::Range(1, kMaxRunThreads));
    app.add_option("--flush-denormals", o->flush_denormals,
                   "Flush subnormal floats to zero in each update (true or false, as "
                   "train.flush_denormals)");
    app.add_flag("--json", *json, "Print JSON");
    return [=] {
      std::string unused;
      o->hidden = parse_hidden_widths(*hidden, &unused);  // checked at parse time
      const Registry registry(Registry::default_search_path());
      print_figures(bench::agent_bench(*o, registry), *json);
      return 0;
    };
  };
}

const RegisterBench sac_bench{"sac", "SAC updates per second on random data from a full buffer",
                              agent_bench_setup("sac")};
const RegisterBench td3_bench{"td3", "TD3 updates per second on random data from a full buffer",
                              agent_bench_setup("td3")};

}  // namespace
}  // namespace bcpo::cli
