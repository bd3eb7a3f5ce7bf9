#include <catch2/catch.hpp>

#include <dlfcn.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kBroken = BCPO_BROKEN_PLUGIN_DIR;
const fs::path kBuilt = BCPO_TEST_PLUGIN_DIR;

std::string plugin_error(std::vector<bcpo::SearchDir> dirs) {
  try {
    bcpo::Registry registry(std::move(dirs));
  } catch (const bcpo::PluginError& e) {
    return e.what();
  }
  FAIL("expected a PluginError");
  return "";
}

bcpo::SamplerArgs one_feature() {
  return {bcpo::ContextSpace({{.name = "kappa",
                               .unit = "",
                               .description = "",
                               .default_value = 1.0,
                               .valid = {0.01, 10},
                               .train = {0.75, 2.0},
                               .ood = {0.5, 2.5},
                               .extreme = {0.1, 5}}})};
}

}  // namespace

TEST_CASE("the built plugins are found and described") {
  const bcpo::Registry registry({{kBuilt, "build tree"}});
  const bcpo::PluginRecord& uniform = registry.find(bcpo::PluginKind::context_sampler, "uniform");
  CHECK(uniform.entry.version == "1.0.0");
  CHECK_FALSE(uniform.entry.description.empty());
  CHECK(uniform.library_path.filename() == "bcpo_uniform.so");
  CHECK(registry.try_find(bcpo::PluginKind::agent, "uniform") == nullptr);
}

TEST_CASE("an unknown name gives the kind, the folders searched and the closest name") {
  const bcpo::Registry registry({{kBuilt, "build tree"}, {"/nonexistent/plugins", "test"}});
  try {
    registry.find(bcpo::PluginKind::context_sampler, "unifrom");
    FAIL("expected a PluginError");
  } catch (const bcpo::PluginError& e) {
    const std::string msg = e.what();
    CHECK_THAT(msg, Contains("no context sampler plugin named 'unifrom'"));
    CHECK_THAT(msg, Contains("did you mean 'uniform'?"));
    CHECK_THAT(msg, Contains("available context samplers: ") && Contains(", uniform"));
    CHECK_THAT(msg, Contains(kBuilt.string() + " (build tree)"));
    CHECK_THAT(msg, Contains("/nonexistent/plugins (test, missing)"));
  }
}

TEST_CASE("an unknown name in a config says the file and line of the name") {
  const bcpo::Registry registry({{kBuilt, "build tree"}});
  bcpo::ConfigNode root = bcpo::parse_yaml("context:\n  sampler: curriculm\n", "run.yaml");
  CHECK_THROWS_WITH(registry.make_context_sampler(*root.find("context"), one_feature()),
                    Contains("run.yaml:2:12") && Contains("context.sampler") &&
                        Contains("no context sampler plugin named 'curriculm'") &&
                        Contains("available context samplers:"));
  bcpo::ConfigNode no_name = bcpo::parse_yaml("agent:\n  lr: 1\n", "run.yaml");
  CHECK_THROWS_WITH(registry.make_agent(*no_name.find("agent"), bcpo::AgentArgs{}),
                    Contains("missing required key 'agent.name'"));
}

TEST_CASE("a plugin built against another API version is refused before it is called") {
  // The broken plugin aborts if its manifest is ever called: reaching the check is the test.
  const std::string msg = plugin_error({{kBroken / "wrong_version", "test"}});
  CHECK_THAT(msg, Contains("bcpo_wrong_version.so"));
  CHECK_THAT(msg, Contains("plugin API version " + std::to_string(bcpo::kPluginApiVersion + 100)));
  CHECK_THAT(msg, Contains("rebuild the plugin"));
}

TEST_CASE("a plugin with another binary layout is refused") {
  const std::string msg = plugin_error({{kBroken / "wrong_layout", "test"}});
  CHECK_THAT(msg, Contains("bcpo_wrong_layout.so"));
  CHECK_THAT(msg, Contains("another binary layout"));
  CHECK_THAT(msg, Contains("an imaginary compiler 0.1"));
}

TEST_CASE("a library without the entry symbol is refused by name, without being loaded") {
  // Its initializer aborts the process: reaching the message means it never ran.
  const std::string msg = plugin_error({{kBroken / "no_entry", "test"}});
  CHECK_THAT(msg, Contains("bcpo_no_entry.so"));
  CHECK_THAT(msg, Contains("no entry symbol 'bcpo_plugin_abi'") && Contains("not loaded"));
}

TEST_CASE(
    "a schema whose default fails its own bound, or that declares a framework key, is "
    "refused at load") {
  const std::string bad_default = plugin_error({{kBroken / "bad_default", "test"}});
  CHECK_THAT(bad_default, Contains("bcpo_bad_default.so") &&
                              Contains("context sampler 'bad_default' declares key 'y' with the "
                                       "default 5, which fails its own check") &&
                              Contains("expected a number in [0, 1], got 5"));
  const std::string reserved = plugin_error({{kBroken / "reserved_key", "test"}});
  CHECK_THAT(reserved, Contains("bcpo_reserved_key.so") &&
                           Contains("declares key 'train', which the framework owns"));
}

TEST_CASE("two libraries of one folder with the same name are refused, naming both") {
  const std::string msg = plugin_error({{kBroken / "duplicate", "test"}});
  CHECK_THAT(msg, Contains("bcpo_twin_a.so"));
  CHECK_THAT(msg, Contains("bcpo_twin_b.so"));
  CHECK_THAT(msg, Contains("context sampler 'twin'"));
}

TEST_CASE("one library declaring a name twice is refused") {
  const std::string msg = plugin_error({{kBroken / "duplicate_in_one", "test"}});
  CHECK_THAT(msg, Contains("bcpo_duplicate_in_one.so") && Contains("'same' twice"));
}

TEST_CASE("a manifest that throws is reported with its file") {
  const std::string msg = plugin_error({{kBroken / "throwing_manifest", "test"}});
  CHECK_THAT(msg, Contains("bcpo_bad_manifest.so"));
  CHECK_THAT(msg, Contains("deliberate failure in the manifest"));
}

TEST_CASE("a file that is not a shared object is refused by name") {
  const fs::path dir = fs::temp_directory_path() / ("bcpo_garbage_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "bcpo_garbage.so") << "this is not an ELF file\n";
  const std::string msg = plugin_error({{dir, "test"}});
  fs::remove_all(dir);
  CHECK_THAT(msg, Contains("bcpo_garbage.so"));
  CHECK_THAT(msg, Contains("is not a shared library"));
}

TEST_CASE("every problem is reported, not only the first") {
  const std::string msg =
      plugin_error({{kBroken / "wrong_version", "a"}, {kBroken / "no_entry", "b"}});
  CHECK_THAT(msg, Contains("bcpo_wrong_version.so") && Contains("bcpo_no_entry.so"));
}

TEST_CASE("a factory that throws gives an error naming the plugin and its library") {
  const bcpo::Registry registry({{kBroken / "throwing_factory", "test"}});
  bcpo::ConfigNode root = bcpo::parse_yaml("context:\n  sampler: explodes\n", "run.yaml");
  CHECK_THROWS_WITH(registry.make_context_sampler(*root.find("context"), one_feature()),
                    Contains("context sampler plugin 'explodes'") && Contains("bcpo_explodes.so") &&
                        Contains("deliberate failure in the factory"));
}

TEST_CASE("an earlier folder shadows a later one") {
  const bcpo::Registry registry({{kBroken / "shadow", "first"}, {kBuilt, "build tree"}});
  const auto& uniform = registry.find(bcpo::PluginKind::context_sampler, "uniform");
  CHECK(uniform.library_path.filename() == "bcpo_shadow_uniform.so");
  REQUIRE(registry.shadowed().size() == 1);
  CHECK(registry.shadowed()[0].library_path.filename() == "bcpo_uniform.so");
}

TEST_CASE("a plugin's library stays loaded while an object it made is alive") {
  const std::string path = (kBuilt / "bcpo_uniform.so").string();
  std::shared_ptr<bcpo::ContextSampler> sampler;
  {
    const bcpo::Registry registry({{kBuilt, "build tree"}});
    bcpo::ConfigNode root = bcpo::parse_yaml("context:\n  sampler: uniform\n", "run.yaml");
    sampler = registry.make_context_sampler(*root.find("context"), one_feature());
  }
  // The registry is gone; the library must not be.
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_NOLOAD);
  REQUIRE(handle != nullptr);
  ::dlclose(handle);
  bcpo::Rng rng(1);
  const bcpo::Context c = sampler->sample(rng);
  CHECK(c.values[0] >= 0.75);
  CHECK(sampler->probability(c) == Approx(0.8));
  sampler.reset();  // runs the destructor in the library, then releases it
}

TEST_CASE("BCPO_PLUGIN_PATH comes first in the default search path") {
  ::setenv("BCPO_PLUGIN_PATH", "/tmp/first:/tmp/second", 1);
  const auto dirs = bcpo::Registry::default_search_path({"/tmp/from_config"});
  ::unsetenv("BCPO_PLUGIN_PATH");
  REQUIRE(dirs.size() == 4);
  CHECK(dirs[0].path == "/tmp/first");
  CHECK(dirs[1].path == "/tmp/second");
  CHECK(dirs[0].origin == "BCPO_PLUGIN_PATH");
  CHECK(dirs[2].path == "/tmp/from_config");
  CHECK(dirs[3].origin == "build tree");  // this test binary is not installed
}

TEST_CASE("a truncated or non-ELF plugin file is refused before dlopen, not a SIGBUS") {
  // Half of a real plugin (an interrupted copy): mapping its segments would touch pages past
  // the end of the file.
  const fs::path dir = fs::temp_directory_path() / ("bcpo_truncated_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path whole = kBuilt / "bcpo_uniform.so";
  const auto size = fs::file_size(whole);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::uintmax_t>>{
           {"bcpo_half.so", size / 2}, {"bcpo_header_only.so", 200}, {"bcpo_tiny.so", 10}}) {
    std::ifstream in(whole, std::ios::binary);
    std::string data(bytes, '\0');
    in.read(data.data(), static_cast<std::streamsize>(bytes));
    std::ofstream(dir / name, std::ios::binary) << data;
  }
  std::ofstream(dir / "bcpo_text.so") << std::string(100, '#') << " not a library at all\n";
  const std::string msg = plugin_error({{dir, "test"}});
  CHECK_THAT(msg, Contains("bcpo_half.so") && Contains("is truncated"));
  CHECK_THAT(msg, Contains("bcpo_header_only.so") && Contains("truncated or damaged"));
  CHECK_THAT(msg, Contains("bcpo_tiny.so") && Contains("too short for an ELF header"));
  CHECK_THAT(msg, Contains("bcpo_text.so") && Contains("no ELF header"));
  fs::remove_all(dir);
}
