// The YAML config loader with composition: the input is a config file that may name
// `defaults:` (resolved against a folder holding a base file and a nested include), and after a
// line "#overrides" one `key=value` override per line, applied as the command line would, then
// the result is written back out as YAML and read again.
#include <filesystem>
#include <fstream>
#include <string>

#include "bcpo/config.hpp"
#include "fuzz_support.hpp"

namespace {

std::filesystem::path defaults_folder() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / "bcpo_fuzz_config";
    std::filesystem::create_directories(d / "base");
    std::ofstream(d / "base" / "env.yaml") << "env: {backend: mujoco, task: hopper}\n"
                                              "agent: {name: sac, lr: 3e-4, hidden: [256, 256]}\n";
    std::ofstream(d / "base.yaml") << "defaults: [base/env.yaml]\nseed: 1\n"
                                      "encoder: &enc {name: kl, latent_dim: 2}\n"
                                      "context: {train: {kappa: [0.75, 2.0]}}\n";
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input = bcpo::fuzz::as_text(data, size);
  const std::size_t split = input.find("\n#overrides\n");
  const std::string_view file = input.substr(0, split);
  const std::string_view overrides =
      split == std::string_view::npos ? std::string_view() : input.substr(split + 12);
  bcpo::fuzz::expect_clean([&] {
    bcpo::ConfigNode config = bcpo::load_config_text(file, "fuzz.yaml", defaults_folder());
    std::size_t begin = 0;
    while (begin < overrides.size()) {
      std::size_t end = overrides.find('\n', begin);
      if (end == std::string_view::npos)
        end = overrides.size();
      bcpo::apply_override(config, overrides.substr(begin, end - begin));
      begin = end + 1;
    }
    const std::string text = bcpo::to_yaml(config);
    // What the program writes it must read back (config.yaml of a run, resume).
    (void)bcpo::parse_yaml(text, "written.yaml");
  });
  return 0;
}
