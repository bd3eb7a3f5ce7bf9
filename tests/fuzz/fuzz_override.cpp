// One command-line override (`a.b.c=value`, the value parsed as YAML) on a realistic config.
#include <string>

#include "bcpo/config.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bcpo::ConfigNode base = bcpo::parse_yaml(
      "name: run\nseed: 0\nenv: {backend: mujoco, task: cartpole, max_steps: 500}\n"
      "encoder: {name: kl, latent_dim: 2, hidden: [512, 512, 128]}\n"
      "agent: {name: sac, lr: 1e-3}\ntrain: {total_steps: 30000}\n"
      "context: {train: {pole_mass: [0.075, 0.2]}, eval: {pole_mass: [0.05, 0.25]}}\n",
      "base.yaml");
  bcpo::ConfigNode config = base;
  bcpo::fuzz::expect_clean([&] {
    bcpo::apply_override(config, bcpo::fuzz::as_text(data, size));
    (void)bcpo::parse_yaml(bcpo::to_yaml(config), "written.yaml");
  });
  return 0;
}
