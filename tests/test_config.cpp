#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

bcpo::ConfigSchema agent_schema() {
  bcpo::ConfigSchema s;
  s.number("lr", 3e-4, "learning rate").greater_than(0);
  s.number("tau", 0.005, "Polyak factor").greater_than(0).at_most(1);
  s.integer("batch", 128, "minibatch size").at_least(1);
  s.boolean("tune_alpha", false, "learn the entropy weight");
  s.string("activation", "relu", "hidden activation").one_of({"relu", "gelu", "tanh"});
  s.integers("hidden", {256, 256}, "hidden layer widths").at_least(1).items(1, 8);
  s.optional("target_entropy", bcpo::ParamType::number, "defaults to -|A|");
  s.optional("critic", bcpo::ParamType::mapping, "critic settings").make_required();
  return s;
}

// Writes files into a fresh temporary folder, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("bcpo_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    std::ofstream(p) << text;
    return p;
  }
  static int& counter() {
    static int n = 0;
    return n;
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const bcpo::ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError");
  return "";
}

void validate(const std::string& yaml) {
  bcpo::ConfigNode root = bcpo::parse_yaml(yaml, "agent.yaml");
  bcpo::validate_section(*root.find("agent"), "agent", agent_schema(), "agent plugin 'sac'",
                         {"name"});
}

}  // namespace

TEST_CASE("an unknown key names file, line, column, key and the closest valid key") {
  const std::string msg =
      error_of([] { validate("agent:\n  name: sac\n  critic: {}\n  lrr: 0.001\n"); });
  CHECK_THAT(msg, Contains("agent.yaml:4:3"));
  CHECK_THAT(msg, Contains("unknown key 'agent.lrr'"));
  CHECK_THAT(msg, Contains("did you mean 'lr'?"));
  CHECK_THAT(msg, Contains("agent plugin 'sac'"));
  CHECK_THAT(msg, Contains("valid keys: activation, batch"));
}

TEST_CASE("an unknown key with no close match lists the valid keys without a guess") {
  const std::string msg = error_of([] { validate("agent:\n  critic: {}\n  zzzzzzzz: 1\n"); });
  CHECK_THAT(msg, Contains("agent.yaml:3:3"));
  CHECK_THAT(msg, !Contains("did you mean"));
  CHECK_THAT(msg, Contains("tune_alpha"));
}

TEST_CASE("wrong types and out-of-range values name the line and what was expected") {
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  lr: -1\n"); }),
             Contains("agent.yaml:3:7") && Contains("key 'agent.lr'") &&
                 Contains("expected a number > 0, got -1"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  tau: 1.5\n"); }),
             Contains("agent.yaml:3") && Contains("a number in (0, 1]"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  batch: 12.5\n"); }),
             Contains("agent.yaml:3") && Contains("an integer >= 1, got 12.5"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  tune_alpha: maybe\n"); }),
             Contains("a boolean"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  lr: \"0.1\"\n"); }),
             Contains("agent.yaml:3") && Contains("expected a number"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  lr: .nan\n"); }),
             Contains("agent.yaml:3"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  lr:\n"); }),
             Contains("agent.yaml:3") && Contains("has no value"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: 3\n"); }),
             Contains("agent.yaml:2") && Contains("a map of keys"));
}

TEST_CASE("list values are checked item by item") {
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  hidden: [256, 0]\n"); }),
             Contains("agent.yaml:3") && Contains("agent.hidden[1]"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  hidden: 256\n"); }),
             Contains("a list of integers"));
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  hidden: []\n"); }),
             Contains("of 1 to 8 items"));
}

TEST_CASE("a string with choices suggests the closest choice") {
  CHECK_THAT(error_of([] { validate("agent:\n  critic: {}\n  activation: gelo\n"); }),
             Contains("agent.yaml:3:15") && Contains("one of: relu, gelu, tanh") &&
                 Contains("did you mean 'gelu'?"));
}

TEST_CASE("a missing required key says which") {
  CHECK_THAT(error_of([] { validate("agent:\n  name: sac\n"); }),
             Contains("agent.yaml:2") && Contains("missing required key 'agent.critic'"));
}

TEST_CASE("validation fills in defaults and keeps given values") {
  bcpo::ConfigNode root = bcpo::parse_yaml("agent:\n  critic: {}\n  lr: 1e-3\n", "agent.yaml");
  bcpo::ConfigNode& agent = *root.find("agent");
  bcpo::validate_section(agent, "agent", agent_schema(), "agent plugin 'sac'");
  bcpo::ConfigSection section(agent, "agent");
  CHECK(section.number("lr") == Approx(1e-3));
  CHECK(section.integer("batch") == 128);
  CHECK(section.integers("hidden") == std::vector<std::int64_t>{256, 256});
  CHECK(section.string("activation") == "relu");
  CHECK_FALSE(section.boolean("tune_alpha"));
  CHECK_FALSE(section.has("target_entropy"));
  CHECK_THAT(error_of([&] { section.number("target_entropy"); }),
             Contains("agent.target_entropy") && Contains("not set"));
}

TEST_CASE("integers accept exponent notation for whole numbers") {
  const auto node = [](const std::string& t) { return bcpo::ConfigNode::scalar(t, {}); };
  CHECK(bcpo::parse_integer(node("1e6")) == 1000000);
  CHECK(bcpo::parse_integer(node("+42")) == 42);
  CHECK_FALSE(bcpo::parse_integer(node("1.5")));
  CHECK_FALSE(bcpo::parse_integer(node("12abc")));
  CHECK_FALSE(bcpo::parse_integer(bcpo::ConfigNode::scalar("7", {}, true)));
  CHECK(bcpo::parse_number(node("-.inf")) == -std::numeric_limits<double>::infinity());
  CHECK(bcpo::parse_bool(node("yes")) == true);
  CHECK(bcpo::parse_bool(node("False")) == false);
}

TEST_CASE("YAML syntax errors and duplicate keys name the file and line") {
  CHECK_THAT(error_of([] { bcpo::parse_yaml("a: [1, 2\nb: 3\n", "broken.yaml"); }),
             Contains("broken.yaml:") && Contains("YAML syntax error"));
  CHECK_THAT(error_of([] { bcpo::parse_yaml("a: 1\nb: 2\na: 3\n", "dup.yaml"); }),
             Contains("dup.yaml:3:1") && Contains("'a' appears twice") &&
                 Contains("first at dup.yaml:1:1"));
}

TEST_CASE("a second YAML document is refused, not dropped") {
  CHECK_THAT(error_of([] { bcpo::parse_yaml("seed: 1\n---\nseed: 3\n", "two.yaml"); }),
             Contains("two.yaml:3:1") && Contains("a second YAML document"));
  CHECK_THAT(error_of([] { bcpo::parse_yaml("seed: 1\n...\nseed: 3\n", "end.yaml"); }),
             Contains("end.yaml:3") && Contains("a second YAML document"));
  // A document's own markers around the one document are fine.
  const bcpo::ConfigNode one = bcpo::parse_yaml("---\nseed: 1\n...\n", "one.yaml");
  CHECK(one.find("seed")->text() == "1");
}

TEST_CASE("a YAML tag is refused, not dropped") {
  CHECK_THAT(error_of([] { bcpo::parse_yaml("seed: !foo 3\n", "tag.yaml"); }),
             Contains("tag.yaml:1:7") && Contains("a YAML tag ('!foo')"));
  CHECK_THAT(error_of([] { bcpo::parse_yaml("agent: !!map {lr: 1}\n", "t.yaml"); }),
             Contains("t.yaml:1:8") && Contains("tag:yaml.org,2002:map"));
  // Quoted and plain values, and an empty value, carry no tag of their own.
  const bcpo::ConfigNode ok = bcpo::parse_yaml("a: '3'\nb: 3\nc:\nd: [1]\n", "ok.yaml");
  CHECK(ok.find("a")->text() == "3");
}

TEST_CASE("a stray flow terminator is refused, not parsed forever") {
  // yaml-cpp 0.7's LoadAll never returns on these (found by fuzz_config and fuzz_override).
  CHECK_THAT(error_of([] { bcpo::parse_yaml(",]", "stray.yaml"); }),
             Contains("stray.yaml:1:1") && Contains("malformed YAML"));
  CHECK_THAT(error_of([] { bcpo::parse_yaml(std::string(",nf=i\x17\0ce", 9), "value"); }),
             Contains("value:") && Contains("malformed YAML"));
  // Empty documents alone are not mistaken for a stuck parser.
  const bcpo::ConfigNode empty_after = bcpo::parse_yaml("seed: 1\n---\n---\n---\n", "e.yaml");
  CHECK(empty_after.find("seed")->text() == "1");
}

TEST_CASE("a map of more keys than a config needs is refused at once") {
  std::string text = "agent:\n";
  for (int i = 0; i < 5000; ++i)
    text += "  k" + std::to_string(i) + ": 1\n";
  CHECK_THAT(
      error_of([&] { bcpo::parse_yaml(text, "wide.yaml"); }),
      Contains("wide.yaml:2:3") && Contains("a map of 5000 keys") && Contains("at most 4096"));
}

TEST_CASE("defaults compose files: later ones and the including file win, maps merge") {
  TempDir dir;
  dir.write("base.yaml", "seed: 1\nagent:\n  name: sac\n  lr: 0.001\n  batch: 64\n");
  dir.write("method.yaml", "agent:\n  batch: 256\nencoder: {name: kl}\n");
  const fs::path top =
      dir.write("run.yaml", "defaults: [base.yaml, method.yaml]\nseed: 3\nagent:\n  lr: 0.01\n");
  const bcpo::ConfigNode root = bcpo::load_config_file(top);
  CHECK(root.find("defaults") == nullptr);
  CHECK(root.find("seed")->text() == "3");
  const bcpo::ConfigNode& agent = *root.find("agent");
  CHECK(agent.find("name")->text() == "sac");
  CHECK(agent.find("lr")->text() == "0.01");
  CHECK(agent.find("batch")->text() == "256");
  CHECK(root.find("encoder")->find("name")->text() == "kl");
  // Each value remembers the file it came from.
  CHECK_THAT(agent.find("batch")->location().file, Contains("method.yaml"));
  CHECK_THAT(agent.find("name")->location().file, Contains("base.yaml"));
  CHECK(agent.find("lr")->location().line == 4);
}

TEST_CASE("a section that names another plugin, or says _replace_, replaces the one below") {
  TempDir dir;
  dir.write("base.yaml",
            "name: run\nencoder: {name: kl, latent_dim: 4, auto_window: true}\n"
            "agent: {name: sac, lr: 0.001, tune_alpha: false}\n");
  // Another plugin's name: its section replaces kl's (whose keys dr would refuse).
  const fs::path other =
      dir.write("dr.yaml", "defaults: [base.yaml]\nencoder: {name: dr}\nagent: {lr: 0.01}\n");
  const bcpo::ConfigNode a = bcpo::load_config_file(other);
  CHECK(a.find("encoder")->entries().size() == 1);
  CHECK(a.find("encoder")->find("name")->text() == "dr");
  // The same name merges key by key, as before.
  CHECK(a.find("agent")->find("tune_alpha")->text() == "false");
  CHECK(a.find("agent")->find("lr")->text() == "0.01");
  // _replace_: true replaces a section of the same plugin; the key itself is not kept.
  const fs::path fresh = dir.write(
      "fresh.yaml", "defaults: [base.yaml]\nencoder: {_replace_: true, name: kl, window: 5}\n");
  const bcpo::ConfigNode b = bcpo::load_config_file(fresh);
  CHECK(b.find("encoder")->find("auto_window") == nullptr);
  CHECK(b.find("encoder")->find("window")->text() == "5");
  CHECK(b.find("encoder")->find("_replace_") == nullptr);
  const fs::path bad =
      dir.write("bad.yaml", "defaults: [base.yaml]\nencoder: {_replace_: maybe, name: kl}\n");
  CHECK_THAT(error_of([&] { bcpo::load_config_file(bad); }),
             Contains("bad.yaml:2") && Contains("'_replace_': expected true or false"));
  // By override: a new name drops the section's other keys; a map replaces the section.
  bcpo::ConfigNode c = bcpo::load_config_file(dir.path / "base.yaml");
  bcpo::apply_override(c, "agent.name=td3");
  CHECK(c.find("agent")->entries().size() == 1);
  bcpo::apply_override(c, "agent.name=td3");  // the same name keeps what is there
  bcpo::apply_override(c, "agent.lr=0.002");
  bcpo::apply_override(c, "agent.name=td3");
  CHECK(c.find("agent")->find("lr")->text() == "0.002");
  bcpo::apply_override(c, "encoder={name: oracle}");
  CHECK(c.find("encoder")->entries().size() == 1);
}

TEST_CASE("defaults errors: a missing file and a cycle name the including line") {
  TempDir dir;
  const fs::path missing = dir.write("a.yaml", "seed: 1\ndefaults: [nope.yaml]\n");
  CHECK_THAT(error_of([&] { bcpo::load_config_file(missing); }),
             Contains("a.yaml:2:12") && Contains("'nope.yaml' not found"));
  dir.write("x.yaml", "defaults: y.yaml\n");
  const fs::path y = dir.write("y.yaml", "defaults: x.yaml\n");
  CHECK_THAT(error_of([&] { bcpo::load_config_file(y); }), Contains("cycle"));
  CHECK_THAT(error_of([&] { bcpo::load_config_file(dir.path / "absent.yaml"); }),
             Contains("absent.yaml") && Contains("not found"));
}

TEST_CASE("overrides set dotted keys, parse values as YAML and say where they came from") {
  bcpo::ConfigNode root = bcpo::parse_yaml("agent:\n  lr: 0.1\nseed: 0\n", "run.yaml");
  bcpo::apply_override(root, "agent.lr=1e-3");
  bcpo::apply_override(root, "seed=3");
  bcpo::apply_override(root, "agent.hidden=[64, 64]");
  bcpo::apply_override(root, "env.task=hopper");
  CHECK(root.find("agent")->find("lr")->text() == "1e-3");
  CHECK(root.find("seed")->text() == "3");
  CHECK(root.find("agent")->find("hidden")->items().size() == 2);
  CHECK(root.find("env")->find("task")->text() == "hopper");
  CHECK_THAT(root.find("agent")->find("lr")->location().file,
             Contains("command-line override 'agent.lr=1e-3'"));
}

TEST_CASE("an override of an unknown key is an error naming the override") {
  bcpo::ConfigNode root = bcpo::parse_yaml("agent:\n  critic: {}\n", "run.yaml");
  bcpo::apply_override(root, "agent.lrr=1e-3");
  CHECK_THAT(error_of([&] {
               bcpo::validate_section(*root.find("agent"), "agent", agent_schema(), "sac");
             }),
             Contains("command-line override 'agent.lrr=1e-3'") &&
                 Contains("unknown key 'agent.lrr'") && Contains("did you mean 'lr'?"));
}

TEST_CASE("malformed overrides are errors") {
  bcpo::ConfigNode root = bcpo::parse_yaml("agent:\n  lr: 0.1\n", "run.yaml");
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, "agent.lr"); }), Contains("key=value"));
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, ".lr=1"); }), Contains("dotted key"));
  const std::string long_bad_key =
      error_of([&] { bcpo::apply_override(root, std::string(60000, 'a') + "..b=1"); });
  CHECK_THAT(long_bad_key, Contains("is not a dotted key"));
  CHECK(long_bad_key.size() < 600);  // quoted by its start, not whole
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, "agent.lr.x=1"); }),
             Contains("'agent.lr' is 0.1") && Contains("run.yaml:2:7"));
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, "defaults=[a.yaml]"); }),
             Contains("cannot be overridden"));
}

// Every recursive walk over a config (convert, merge, emit, copy, destruction) must stay far
// from the stack's end: an override with thousands of dotted segments used to build a map that
// deep (10000 took 17 s and 20000 over 2 GiB under the fuzzer's ASan build).
TEST_CASE("a config or an override nested deeper than 64 levels is refused, not a crash") {
  const auto nested_flow = [](int levels) {
    std::string text = "a: ";
    for (int i = 0; i < levels; ++i)
      text += "{b: ";
    text += "1";
    text += std::string(static_cast<std::size_t>(levels), '}');
    return text + "\n";
  };
  // "a" is level 1: 63 more maps and the scalar make 64, one more is too deep.
  CHECK_NOTHROW(bcpo::parse_yaml(nested_flow(63), "deep.yaml"));
  CHECK_THAT(error_of([&] { bcpo::parse_yaml(nested_flow(64), "deep.yaml"); }),
             Contains("deep.yaml:1:") && Contains("nested more than 64 levels"));
  // Past yaml-cpp's own limit (2000 levels, "bad file") the message is the same.
  CHECK_THAT(error_of([&] { bcpo::parse_yaml(nested_flow(5000), "deep.yaml"); }),
             Contains("deep.yaml:1:") && Contains("nested more than 64 levels"));

  bcpo::ConfigNode root = bcpo::parse_yaml("seed: 0\n", "run.yaml");
  std::string dotted = "k";
  for (int i = 1; i < 64; ++i)
    dotted += ".k";
  CHECK_NOTHROW(bcpo::apply_override(root, dotted + "=1"));
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, dotted + ".k=1"); }),
             Contains("command-line override 'k.k.k") && Contains("nested more than 64"));
  // The key's depth and the value's add up.
  CHECK_THAT(error_of([&] { bcpo::apply_override(root, dotted + "={x: 1}"); }),
             Contains("nested more than 64"));
  std::string thousands = "k";
  for (int i = 0; i < 20000; ++i)
    thousands += ".k";
  const std::string message = error_of([&] { bcpo::apply_override(root, thousands + "=1"); });
  CHECK_THAT(message, Contains("nested more than 64"));
  CHECK(message.size() < 600);  // the override is quoted by its start, not whole
  // What stays is well formed: it prints and reads back.
  CHECK_NOTHROW(bcpo::parse_yaml(bcpo::to_yaml(root), "written.yaml"));
}

// The fuzzer's finding in CI: an alias inside the node it names made the YAML graph a cycle, and
// reading it recursed until the stack overflowed.
TEST_CASE("a YAML alias inside the node it names is an error, an ordinary alias is not") {
  CHECK_THAT(error_of([] { bcpo::parse_yaml("a: &x [1, *x]\n", "cycle.yaml"); }),
             Contains("cycle.yaml:1:") && Contains("contains it (a cycle)"));
  CHECK_THAT(error_of([] { bcpo::parse_yaml("a: &x {b: {c: *x}}\n", "cycle.yaml"); }),
             Contains("a cycle"));
  const bcpo::ConfigNode shared =
      bcpo::parse_yaml("a: &x {lr: 0.1}\nb: *x\nc: [*x, *x]\n", "alias.yaml");
  CHECK(shared.find("b")->find("lr")->text() == "0.1");
  CHECK(shared.find("c")->items().size() == 2);
}

TEST_CASE("a defaults list of more than 64 files is refused") {
  TempDir dir;
  dir.write("base.yaml", "seed: 1\n");
  std::string many = "defaults: [";
  for (int i = 0; i < 65; ++i)
    many += std::string(i ? ", " : "") + "base.yaml";
  const fs::path top = dir.write("run.yaml", many + "]\n");
  CHECK_THAT(error_of([&] { bcpo::load_config_file(top); }),
             Contains("run.yaml:1:") && Contains("names 65 files") && Contains("at most 64"));
  const fs::path ok = dir.write("ok.yaml", "defaults: [base.yaml, base.yaml]\nseed: 2\n");
  CHECK(bcpo::load_config_file(ok).find("seed")->text() == "2");
}

TEST_CASE("the resolved config prints as YAML that parses back to the same values") {
  bcpo::ConfigNode root = bcpo::parse_yaml(
      "name: run\nagent:\n  hidden: [64, 64]\n  tag: \"007\"\n  nested: {a: 1}\n", "run.yaml");
  const std::string text = bcpo::to_yaml(root);
  const bcpo::ConfigNode again = bcpo::parse_yaml(text, "again.yaml");
  CHECK(again.find("name")->text() == "run");
  CHECK(again.find("agent")->find("hidden")->items()[1].text() == "64");
  CHECK(again.find("agent")->find("tag")->quoted());
  CHECK(again.find("agent")->find("tag")->text() == "007");
  CHECK(again.find("agent")->find("nested")->find("a")->text() == "1");
}

TEST_CASE("closest_match finds plausible typos only") {
  const std::vector<std::string> keys{"learning_rate", "batch", "tau"};
  CHECK(bcpo::closest_match("learnig_rate", keys) == "learning_rate");
  CHECK(bcpo::closest_match("Batch", keys) == "batch");
  CHECK(bcpo::closest_match("completely_else", keys).empty());
}
