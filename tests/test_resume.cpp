// Checkpoints and `bcpo train --resume`: an interrupted run (SIGTERM, SIGKILL) resumed from its
// checkpoint ends with the very parameters of an uninterrupted run; damaged checkpoints and
// checkpoints of another config are refused without touching the run folder.
#include <catch2/catch.hpp>

#include "background_run.hpp"
#include "bcpo/config.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/run_config.hpp"
#include "bcpo/train_options.hpp"
#include "run_command.hpp"
#include "tensorboard_points.hpp"

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using Result = bcpo::test::CommandResult;
using bcpo::test::metrics_without_timing;
using bcpo::test::wait_exit;

Result run(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

pid_t start(const std::string& args, const fs::path& log) {
  return bcpo::test::start_background("'" BCPO_EXE "' " + args, log);
}

bool wait_for(const fs::path& file, pid_t pid) {
  return bcpo::test::wait_for_file(file, pid);
}

std::string read(const fs::path& p) {
  return bcpo::test::read_file(p);
}

fs::path temp_dir(const std::string& name) {
  return bcpo::test::fresh_temp_dir("resume", name);
}

// BCPO (kl) on the native CartPole with two varied features, small networks, checkpoints every
// 400 steps: long enough to be interrupted, short enough for a unit test.
const std::string kRun = "train " BCPO_SOURCE_DIR
                         "/configs/cartpole_sac.yaml"
                         " 'context.train={pole_mass: [0.075, 0.2], cart_mass: [0.75, 2.0]}'"
                         " agent.actor_hidden=[64,64] agent.critic_hidden=[64,64]"
                         " encoder.name=kl encoder.hidden=[32,32] train.encoder_batch_size=32"
                         " train.encoder_pretrain_steps=20 train.encoder_updates=5"
                         " train.total_steps=4000 train.warmup_steps=300 train.batch_size=64"
                         " train.eval_every=1000 train.eval_episodes=2 train.eval_grid_episodes=1"
                         " train.checkpoint_every=400 --quiet";

// kRun with one of its overrides changed (a key is given once on a command line).
std::string run_with(const std::string& key, const std::string& value) {
  std::string args = kRun;
  const auto at = args.find(" " + key + "=");
  REQUIRE(at != std::string::npos);
  const auto end = args.find(' ', at + 1);
  args.replace(at, end - at, " " + key + "=" + value);
  return args;
}

// Rewrites the checkpoint with its stored config passed through `edit`, every other record
// copied as it was (what a checkpoint of an older bcpo looks like, for instance).
void edit_checkpoint_config(const fs::path& file,
                            const std::function<std::string(std::string)>& edit) {
  namespace nn = bcpo::nn;
  const nn::ArchiveReader in = nn::ArchiveReader::read_file(file);
  nn::ArchiveWriter out;
  for (const std::string& name : in.names()) {
    const auto [rows, cols] = in.shape(name);
    if (name == "config") {
      out.add_bytes(name, edit(in.bytes(name)));
    } else if (in.check(name, nn::kBytesRecord, rows, cols).empty()) {
      out.add_bytes(name, in.bytes(name));
    } else if (in.check(name, nn::kInt64Record, rows, cols).empty()) {
      out.add_integer(name, in.integer(name));
    } else if (in.check(name, nn::kFloat32Record, rows, cols).empty()) {
      nn::Matrix<float> m(rows, cols);
      in.get(name, m);
      out.add(name, m);
    } else {
      nn::Matrix<double> m(rows, cols);
      in.get(name, m);
      out.add(name, m);
    }
  }
  out.write_file(file);
}

void check_same_run(const fs::path& a, const fs::path& b) {
  CHECK(read(a / "model" / "agent.state") == read(b / "model" / "agent.state"));
  CHECK(read(a / "model" / "encoder.state") == read(b / "model" / "encoder.state"));
  CHECK(metrics_without_timing(a / "metrics.csv") == metrics_without_timing(b / "metrics.csv"));
  CHECK(read(a / "eval.csv") == read(b / "eval.csv"));
  // The TensorBoard log too: the resumed run cut its file back to the checkpoint and appended,
  // so no step is written twice and the points are the uninterrupted run's.
  if (bcpo::tensorboard::available()) {
    std::vector<std::string> stops;
    const auto resumed = bcpo::test::tensorboard_points(b, &stops);
    CHECK(resumed == bcpo::test::tensorboard_points(a));
    CHECK(stops == std::vector<std::string>{""});  // one file, whole records only
    CHECK_FALSE(resumed.empty());
  }
}

// `args` run whole into `whole`, and into `cut` stopped by SIGTERM at its first checkpoint and
// resumed: the two runs must end the same.
void check_sigterm_resume(const std::string& args, const fs::path& whole, const fs::path& cut) {
  REQUIRE(run(args + " --out '" + whole.string() + "'").exit_code == 0);
  fs::create_directories(cut);
  const pid_t pid = start(args + " --out '" + cut.string() + "'", cut / "log.txt");
  REQUIRE(wait_for(cut / "checkpoint.bcpo", pid));
  ::kill(pid, SIGTERM);
  INFO(read(cut / "log.txt"));
  REQUIRE(wait_exit(pid) == 128 + SIGTERM);
  const Result resumed = run("train --resume '" + cut.string() + "' --quiet");
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  check_same_run(whole, cut);
}

}  // namespace

TEST_CASE(
    "resume: SIGTERM checkpoints and exits, and the resumed run ends as an uninterrupted one") {
  const fs::path whole = temp_dir("whole"), cut = temp_dir("sigterm");
  const Result reference = run(kRun + " --out '" + whole.string() + "'");
  INFO(reference.output);
  REQUIRE(reference.exit_code == 0);
  CHECK(fs::exists(whole / "checkpoint.bcpo"));  // the final checkpoint

  fs::create_directories(cut);
  const pid_t pid = start(kRun + " --out '" + cut.string() + "'", cut / "log.txt");
  REQUIRE(wait_for(cut / "checkpoint.bcpo", pid));
  ::kill(pid, SIGTERM);
  const int code = wait_exit(pid);
  INFO(read(cut / "log.txt"));
  REQUIRE(code == 128 + SIGTERM);
  CHECK_THAT(read(cut / "log.txt"), Contains("interrupted_at_step:"));
  CHECK_FALSE(fs::exists(cut / "model"));

  const Result resumed = run("train --resume '" + cut.string() + "' --quiet");
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  check_same_run(whole, cut);
}

TEST_CASE("resume: after SIGKILL the run continues from its last checkpoint, exactly") {
  // A long warm-up: the first checkpoints come before the first update, while metrics rows
  // still wait for their header.
  const std::string long_warmup = run_with("train.warmup_steps", "1500");
  const fs::path whole = temp_dir("whole2"), cut = temp_dir("sigkill");
  REQUIRE(run(long_warmup + " --out '" + whole.string() + "'").exit_code == 0);
  fs::create_directories(cut);
  const pid_t pid = start(long_warmup + " --out '" + cut.string() + "'", cut / "log.txt");
  REQUIRE(wait_for(cut / "checkpoint.bcpo", pid));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past the checkpoint
  ::kill(pid, SIGKILL);
  bool signaled = false;
  wait_exit(pid, &signaled);
  REQUIRE(signaled);  // killed before it finished: this test needs the run to be cut
  const Result resumed = run("train --resume '" + cut.string() + "' --quiet");
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  check_same_run(whole, cut);
}

TEST_CASE("resume: the encoder's update credit (encoder_updates_per_steps) travels too") {
  // N_enc per 170 steps: the credit left over at a checkpoint decides the next episode's updates.
  const std::string per_steps = kRun + " train.encoder_updates_per_steps=170";
  const fs::path whole = temp_dir("whole_credit"), cut = temp_dir("sigterm_credit");
  check_sigterm_resume(per_steps, whole, cut);
}

TEST_CASE("resume: the held-out split and its estimate (train.mi_heldout_every) travel too") {
  // One episode in 3 held out of the encoder's batches, the sufficiency check on their estimate.
  const std::string heldout = kRun + " train.mi_heldout_every=3 train.sufficiency_estimate=heldout";
  const fs::path whole = temp_dir("whole_heldout"), cut = temp_dir("sigterm_heldout");
  check_sigterm_resume(heldout, whole, cut);
  // The estimate is in metrics.csv beside the in-sample one, and it is a number.
  const std::string metrics = read(whole / "metrics.csv");
  const std::string header = metrics.substr(0, metrics.find('\n'));
  CHECK_THAT(header, Contains(",mi_estimate,fano_bound,mi_heldout,"));
  CHECK_THAT(read(whole / "summary.json"), !Contains("\"mi_heldout\": null"));
}

TEST_CASE("resume: the policy kept for train.final_policy best travels in the checkpoint") {
  // Evaluations from step 200 on: the first checkpoint (after step 400) already holds a kept
  // policy, which the resumed run must restore at its end exactly as the uninterrupted one does.
  const std::string keep_best = run_with("train.eval_every", "200") + " train.final_policy=best";
  const fs::path whole = temp_dir("best_whole"), cut = temp_dir("best_cut");
  const Result reference = run(keep_best + " --out '" + whole.string() + "'");
  INFO(reference.output);
  REQUIRE(reference.exit_code == 0);
  fs::create_directories(cut);
  const pid_t pid = start(keep_best + " --out '" + cut.string() + "'", cut / "log.txt");
  REQUIRE(wait_for(cut / "checkpoint.bcpo", pid));
  ::kill(pid, SIGTERM);
  REQUIRE(wait_exit(pid) == 128 + SIGTERM);
  const Result resumed = run("train --resume '" + cut.string() + "' --quiet");
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  check_same_run(whole, cut);
  const auto final_policy = [](const fs::path& dir) {
    const std::string summary = read(dir / "summary.json");
    const auto at = summary.find("\"final_policy_step\"");
    REQUIRE(at != std::string::npos);
    return summary.substr(at, summary.find(',', at) - at);
  };
  CHECK(final_policy(whole) == final_policy(cut));
  CHECK_THAT(read(whole / "summary.json"), Contains("\"final_policy\": \"best\""));
}

TEST_CASE("resume: damaged checkpoints and checkpoints of another config are refused") {
  const fs::path dir = temp_dir("damaged");
  const std::string short_run = run_with("train.total_steps", "1200");
  REQUIRE(run(short_run + " --out '" + dir.string() + "'").exit_code == 0);
  const fs::path checkpoint = dir / "checkpoint.bcpo";
  const std::string good = read(checkpoint);
  const std::string metrics = read(dir / "metrics.csv");
  const auto write = [&](const std::string& bytes) {
    std::ofstream out(checkpoint, std::ios::binary | std::ios::trunc);
    out << bytes;
  };

  SECTION("a flipped byte") {
    std::string bad = good;
    bad[bad.size() / 2] ^= 0x5a;
    write(bad);
    const Result r = run("train --resume '" + dir.string() + "' train.total_steps=2000 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("checkpoint.bcpo") && Contains("corrupted"));
  }
  SECTION("a truncated file") {
    write(good.substr(0, good.size() / 3));
    const Result r = run("train --resume '" + dir.string() + "' train.total_steps=2000 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("checkpoint.bcpo") && Contains("truncated"));
  }
  SECTION("a link to a device, or a folder") {
    fs::remove(checkpoint);
    fs::create_symlink("/dev/zero", checkpoint);
    Result r = run("train --resume '" + dir.string() + "' train.total_steps=2000 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("checkpoint.bcpo: cannot read: not a regular file"));
    fs::remove(checkpoint);
    fs::create_directory(checkpoint);
    r = run("train --resume '" + dir.string() + "' train.total_steps=2000 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("checkpoint.bcpo: cannot read: a folder"));
    CHECK(read(dir / "metrics.csv") == metrics);
  }
  SECTION("another config") {
    // The checkpoint of a run with other network shapes, put into this run's folder.
    const fs::path other = temp_dir("other");
    std::string other_shape = short_run;
    other_shape.replace(other_shape.find("agent.critic_hidden=[64,64]"), 27,
                        "agent.critic_hidden=[32,32]");
    REQUIRE(run(other_shape + " --out '" + other.string() + "'").exit_code == 0);
    fs::copy_file(other / "checkpoint.bcpo", checkpoint, fs::copy_options::overwrite_existing);
    const Result r = run("train --resume '" + dir.string() + "' train.total_steps=2000 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("checkpoint.bcpo") && Contains("another config") &&
                             Contains("critic_hidden"));
  }
  SECTION("an override that would change the run") {
    const Result r = run("train --resume '" + dir.string() + "' agent.lr=1e-2 --quiet");
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains("agent.lr=1e-2") && Contains("only train.total_steps"));
  }
  // Nothing in the folder changed.
  CHECK(read(dir / "metrics.csv") == metrics);
}

TEST_CASE("resume: a finished run is extended with a larger budget") {
  const fs::path dir = temp_dir("extend");
  REQUIRE(run(run_with("train.total_steps", "1200") + " --out '" + dir.string() + "'").exit_code ==
          0);
  const Result r = run("train --resume '" + dir.string() + "' train.total_steps=1600 --quiet");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(read(dir / "summary.json"), Contains("\"total_steps\": 1600"));
  // The thread count changes no result, so a resume may take another one (the checkpoint of a
  // 1-thread run, continued on 2).
  const fs::path one_thread = temp_dir("extend_threads");
  REQUIRE(run(run_with("train.total_steps", "1200") + " train.threads=1 --out '" +
              one_thread.string() + "'")
              .exit_code == 0);
  const Result threads = run("train --resume '" + one_thread.string() +
                             "' train.total_steps=1600 train.threads=2 --quiet");
  INFO(threads.output);
  CHECK(threads.exit_code == 0);
  CHECK_THAT(read(one_thread / "summary.json"), Contains("\"total_steps\": 1600"));
  const Result none = run("train --resume '" + temp_dir("missing").string() + "' --quiet");
  CHECK(none.exit_code == 1);
  CHECK_THAT(none.output, Contains("not a run folder"));
}

TEST_CASE("resume: every later train key is in the resolved config at its declared default") {
  // What the resume and the grid fingerprint rely on: the key has a line of its own in the
  // resolved text, at the default the table says (a config that sets none of them: the
  // embedded default sets train.final_policy).
  const bcpo::ConfigNode root =
      bcpo::load_run_config(fs::path(BCPO_SOURCE_DIR "/configs/pendulum_sac.yaml"), {});
  const std::string yaml = bcpo::to_yaml(root);
  REQUIRE_FALSE(bcpo::later_train_keys().empty());
  for (const bcpo::LaterTrainKey& later : bcpo::later_train_keys()) {
    INFO(later.key);
    const bcpo::ConfigNode* value = root.find("train")->find(later.key);
    REQUIRE(value != nullptr);
    CHECK(value->text() == later.default_value);
    // value_before may equal the default (train.final_policy: its default is what runs did
    // before the key), but it must be a value the key accepts.
    CHECK_NOTHROW(bcpo::load_run_config(
        std::nullopt, {"train." + std::string(later.key) + "=" + later.value_before}));
    CHECK(bcpo::resolved_config_has_train_key(yaml, later.key));
    const std::string line = "  " + std::string(later.key) + ": " + later.default_value + "\n";
    std::string without = yaml;
    REQUIRE(without.find(line) != std::string::npos);
    without.erase(without.find(line), line.size());
    CHECK_FALSE(bcpo::resolved_config_has_train_key(without, later.key));
  }
}

TEST_CASE("resume: a run from before train.flush_denormals continues with IEEE updates") {
  const fs::path dir = temp_dir("before_flush");
  REQUIRE(run(run_with("train.total_steps", "1200") + " train.flush_denormals=false --out '" +
              dir.string() + "'")
              .exit_code == 0);
  // What an older bcpo wrote: the same config without the key, in the folder and the checkpoint.
  const std::string line = "  flush_denormals: false\n";
  const auto without_key = [&](std::string config) {
    const auto at = config.find(line);
    REQUIRE(at != std::string::npos);
    return config.erase(at, line.size());
  };
  edit_checkpoint_config(dir / "checkpoint.bcpo", without_key);
  {
    const std::string config = without_key(read(dir / "config.yaml"));
    std::ofstream(dir / "config.yaml") << config;
  }
  const Result r = run("train --resume '" + dir.string() + "' train.total_steps=1600 --quiet");
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK_THAT(read(dir / "summary.json"),
             Contains("\"total_steps\": 1600") && Contains("\"flush_denormals\": false"));
  // A run of this version that flushed does not resume without flushing.
  const fs::path flushed = temp_dir("flushed");
  REQUIRE(
      run(run_with("train.total_steps", "1200") + " --out '" + flushed.string() + "'").exit_code ==
      0);
  edit_checkpoint_config(flushed / "checkpoint.bcpo", [](std::string config) {
    const std::string on = "  flush_denormals: true\n";
    const auto at = config.find(on);
    REQUIRE(at != std::string::npos);
    return config.replace(at, on.size(), "  flush_denormals: false\n");
  });
  const Result refused =
      run("train --resume '" + flushed.string() + "' train.total_steps=1600 --quiet");
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.output, Contains("flush_denormals"));
}
