#pragma once
// The grid of tiny runs the launcher tests share: SAC on the native CartPole and Pendulum, 2
// learning rates, 2 seeds (8 runs of a few seconds), with a launcher section of the caller's.
#include <filesystem>
#include <string>

namespace bcpo::test {

inline std::string tiny_grid(const std::filesystem::path& out, int steps,
                             const std::string& launcher = "{name: local, jobs: 2}") {
  return "name: tiny\n"
         "out: " +
         out.string() +
         "\n"
         "configs: [" BCPO_SOURCE_DIR "/configs/cartpole_sac.yaml, " BCPO_SOURCE_DIR
         "/configs/pendulum_sac.yaml]\n"
         "axes:\n  agent.lr: [1e-3, 3e-4]\n"
         "seeds: [0, 1]\n"
         "overrides:\n"
         "  train.total_steps: " +
         std::to_string(steps) +
         "\n"
         "  train.warmup_steps: 200\n  train.eval_every: 500\n  train.eval_episodes: 1\n"
         "  train.eval_grid_episodes: 1\n  train.checkpoint_every: 200\n"
         "  agent.actor_hidden: [32, 32]\n  agent.critic_hidden: [32, 32]\n"
         "launcher: " +
         launcher + "\n";
}

}  // namespace bcpo::test
