// TensorBoard event files: the TFRecord framing and its CRCs, the bytes of an Event as
// TensorBoard's field numbers lay them out, the writer (no allocation per scalar, a full disk),
// the trainer's log (every scalar equal to metrics.csv at its step, a failure that warns once
// and leaves the run alone), and `bcpo tb`.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/tensorboard_events.hpp"
#include "bcpo/tensorboard_log.hpp"
#include "bcpo/tfrecord.hpp"
#include "counting_new.hpp"
#include "csv.hpp"
#include "run_command.hpp"
#include "tensorboard_points.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;
namespace tb = bcpo::tensorboard;

// Catch2 2 has no SKIP: a build without protobuf passes these with a warning.
#define REQUIRE_TENSORBOARD_BUILD()          \
  if (!tb::available()) {                    \
    WARN("built without protobuf: skipped"); \
    return;                                  \
  }

namespace {

// A new empty folder.
fs::path temp_dir(const std::string& name) {
  const fs::path dir = bcpo::test::fresh_temp_dir("tensorboard", name);
  fs::create_directories(dir);
  return dir;
}

// A run folder's path, not created (bcpo train creates it).
fs::path run_dir(const std::string& name) {
  return bcpo::test::fresh_temp_dir("tensorboard", name);
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary) << bytes;
}

std::string hex(const std::string& bytes) {
  std::string out;
  for (unsigned char c : bytes) {
    static const char* digits = "0123456789abcdef";
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

}  // namespace

TEST_CASE("tfrecord: CRC-32C is the Castagnoli CRC, masked as TFRecord masks it") {
  // The standard check value of CRC-32C (iSCSI, RFC 3720 B.4) and of its all-zero test vector.
  CHECK(bcpo::tfrecord::crc32c("123456789") == 0xE3069283u);
  CHECK(bcpo::tfrecord::crc32c(std::string(32, '\0')) == 0x8A9136AAu);
  const std::uint32_t crc = bcpo::tfrecord::crc32c("123456789");
  CHECK(bcpo::tfrecord::masked_crc32c("123456789") == ((crc >> 15) | (crc << 17)) + 0xa282ead8u);
}

TEST_CASE("tfrecord: records read back whole, and a cut or damaged file up to its last whole one") {
  const fs::path dir = temp_dir("framing");
  std::string bytes;
  bcpo::tfrecord::append_record(bytes, "first");
  bcpo::tfrecord::append_record(bytes, std::string(300, 'x'));
  bcpo::tfrecord::append_record(bytes, "");
  REQUIRE(bytes.size() == 3 * 16 + 5 + 300);
  // The length is little-endian, then its masked CRC.
  CHECK(hex(bytes.substr(0, 8)) == "0500000000000000");
  write_bytes(dir / "whole", bytes);
  const auto whole = bcpo::tfrecord::read_records(dir / "whole");
  CHECK(whole.stop.empty());
  CHECK(whole.records == std::vector<std::string>{"first", std::string(300, 'x'), ""});
  CHECK(whole.whole_bytes == bytes.size());

  // A run killed mid-record: every whole record before the cut is still read.
  for (std::size_t cut :
       {bytes.size() - 1, std::size_t{16 + 5 + 6}, std::size_t{16 + 5 + 12 + 300}}) {
    write_bytes(dir / "cut", bytes.substr(0, cut));
    const auto part = bcpo::tfrecord::read_records(dir / "cut");
    INFO(cut);
    CHECK_THAT(part.stop, Contains("cut short"));
    CHECK(part.records.size() == (cut > 16 + 5 + 16 + 300 ? 2u : 1u));
    CHECK(part.whole_bytes == (cut > 16 + 5 + 16 + 300 ? 16u + 5 + 16 + 300 : 16u + 5));
  }
  std::string damaged = bytes;
  damaged[16 + 5 + 12 + 10] ^= 1;  // a bit of the second record's data
  write_bytes(dir / "damaged", damaged);
  const auto bad = bcpo::tfrecord::read_records(dir / "damaged");
  CHECK_THAT(bad.stop, Contains("data's CRC does not match at byte 21"));
  CHECK(bad.records.size() == 1);
  damaged = bytes;
  damaged[2] ^= 1;  // the first length
  write_bytes(dir / "damaged", damaged);
  CHECK_THAT(bcpo::tfrecord::read_records(dir / "damaged").stop,
             Contains("length's CRC does not match at byte 0"));
  CHECK_THROWS_WITH(bcpo::tfrecord::read_records(dir / "missing"), Contains("cannot open"));
}

TEST_CASE("tensorboard: a scalar event has the bytes of TensorBoard's Event with its field numbers",
          "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  const fs::path file = temp_dir("golden") / "events.out.tfevents.1.test";
  {
    tb::EventFileWriter writer(file);
    writer.scalar("a", 2, 1.0f, 1.5);
    writer.flush();
  }
  const auto records = bcpo::tfrecord::read_records(file);
  REQUIRE(records.stop.empty());
  REQUIRE(records.records.size() == 2);
  // Event: wall_time (1, double) 1.5, step (2, varint) 2, summary (5) { value (1) { tag (1) "a",
  // simple_value (2, float) 1.0 } }.
  CHECK(hex(records.records[1]) ==
        "09000000000000f83f"  // wall_time
        "1002"                // step
        "2a0a"                // summary, 10 bytes
        "0a08"                // value, 8 bytes
        "0a0161"              // tag "a"
        "150000803f");        // simple_value 1.0f
  const tb::EventFile read = tb::read_event_file(file);
  REQUIRE(read.events.size() == 2);
  CHECK(read.events[0].file_version == "brain.Event:2");
  CHECK(read.events[0].wall_time > 1.6e9);  // the version record carries the time it was opened
}

TEST_CASE("tensorboard: text and hparams records read back with their plugins", "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  const fs::path file = temp_dir("plugins") / "events.out.tfevents.1.test";
  {
    tb::EventFileWriter writer(file);
    tb::HParam lr{"agent.lr", tb::HParam::Kind::number, 3e-4, false, ""};
    tb::HParam name{"env.name", tb::HParam::Kind::text, 0, false, "cartpole"};
    tb::HParam flag{"train.flush_denormals", tb::HParam::Kind::boolean, 0, true, ""};
    writer.session_start({lr, name, flag}, "config-1", 100.0);
    writer.text("config", 7, "    seed: 0\n", 101.0);
    writer.session_end(true, 102.0);
    writer.flush();
  }
  const tb::EventFile read = tb::read_event_file(file);
  REQUIRE(read.stop.empty());
  REQUIRE(read.events.size() == 4);
  const tb::EventValue& start = read.events[1].values.at(0);
  CHECK(start.tag == "_hparams_/session_start_info");
  CHECK(start.plugin == "hparams");
  CHECK(start.group == "config-1");
  CHECK(start.hparams == std::map<std::string, std::string>{{"agent.lr", "0.0003"},
                                                            {"env.name", "cartpole"},
                                                            {"train.flush_denormals", "true"}});
  const tb::EventValue& text = read.events[2].values.at(0);
  CHECK(text.plugin == "text");
  CHECK(text.text == "    seed: 0\n");
  CHECK(read.events[2].step == 7);
  CHECK(read.events[3].values.at(0).status == 1);  // STATUS_SUCCESS
}

TEST_CASE("tensorboard: scalars allocate nothing once a tag as long was written", "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  const fs::path file = temp_dir("alloc") / "events.out.tfevents.1.test";
  tb::EventFileWriter writer(file);
  const std::vector<std::string> tags{"train/return", "agent/critic_loss", "encoder/mi_estimate"};
  for (const auto& tag : tags)
    writer.scalar(tag, 0, 1.0f, 1.0);
  const long before = bcpo::test::heap_allocations();
  for (int i = 1; i <= 3000; ++i)
    writer.scalar(tags[i % tags.size()], i, 0.25f * i, 2.0 + i);
  CHECK(bcpo::test::heap_allocations() == before);
  writer.flush();
  CHECK(tb::read_event_file(file).events.size() == 1 + 3 + 3000);
}

TEST_CASE("tensorboard: a full disk is an error naming the file", "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  if (!fs::exists("/dev/full")) {
    WARN("no /dev/full: skipped");
    return;
  }
  // The writer buffers: the error comes at the flush, or at a write once the buffer is full.
  tb::EventFileWriter writer("/dev/full");
  writer.scalar("train/return", 1, 1.0f, 1.0);
  CHECK_THROWS_WITH(writer.flush(), Contains("/dev/full: write failed"));
  tb::EventFileWriter many("/dev/full");
  CHECK_THROWS_WITH(
      [&] {
        for (int i = 0; i < 100000; ++i)
          many.scalar("train/return", i, 1.0f, 1.0);
        many.flush();
      }(),
      Contains("No space left on device"));
}

TEST_CASE("tensorboard: metrics.csv columns map to grouped tags") {
  CHECK(bcpo::tensorboard_tag("step", false).empty());
  CHECK(bcpo::tensorboard_tag("return", false) == "train/return");
  CHECK(bcpo::tensorboard_tag("context_kappa", false) == "context/kappa");
  CHECK(bcpo::tensorboard_tag("steps_per_second", false) == "perf/steps_per_second");
  CHECK(bcpo::tensorboard_tag("critic_loss", true) == "agent/critic_loss");
  CHECK(bcpo::tensorboard_tag("beta", false) == "bcpo/beta");
  CHECK(bcpo::tensorboard_tag("window", false) == "bcpo/window");
  CHECK(bcpo::tensorboard_tag("mi_heldout", false) == "encoder/mi_heldout");
  CHECK(bcpo::tensorboard_tag("encoder_mi_estimate", false) == "encoder_update/mi_estimate");
  CHECK(bcpo::tensorboard_tag("mi_estimate", false) == "encoder/mi_estimate");
}

TEST_CASE("tensorboard: a config's scalars become typed hyperparameters under dotted names") {
  const bcpo::ConfigNode config = bcpo::parse_yaml(
      "seed: 3\nagent: {name: sac, lr: 0.001, actor_hidden: [64, 64]}\n"
      "train: {flush_denormals: true, eval_grid: ood, label: '12'}\n",
      "test.yaml");
  std::map<std::string, tb::HParam> by_name;
  for (const auto& h : bcpo::config_hparams(config))
    by_name[h.name] = h;
  REQUIRE(by_name.size() == 7);
  CHECK(by_name["seed"].kind == tb::HParam::Kind::number);
  CHECK(by_name["seed"].number == 3);
  CHECK(by_name["agent.lr"].number == 0.001);
  CHECK(by_name["agent.name"].text == "sac");
  CHECK(by_name["agent.actor_hidden"].kind == tb::HParam::Kind::text);
  CHECK_THAT(by_name["agent.actor_hidden"].text, Contains("64"));
  CHECK(by_name["train.flush_denormals"].kind == tb::HParam::Kind::boolean);
  CHECK(by_name["train.label"].kind == tb::HParam::Kind::text);  // quoted: a string
}

TEST_CASE("tensorboard: a log that cannot be written warns once and the run goes on",
          "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  const fs::path dir = temp_dir("unwritable");
  write_bytes(dir / "not_a_folder", "x");
  std::vector<std::string> warnings;
  bcpo::TensorBoardLog log(dir / "not_a_folder" / "run", true, 10.0,
                           [&](const std::string& w) { warnings.push_back(w); });
  REQUIRE_NOTHROW(log.start(bcpo::parse_yaml("seed: 1\n", "t.yaml")));
  CHECK_FALSE(log.active());
  bcpo::MetricsHeader header;
  REQUIRE_NOTHROW(
      log.add_row(header, bcpo::MetricsRow{{"10", "1", "5", "10", "100", "0"}, {}, {}}));
  REQUIRE_NOTHROW(log.add_evaluation(10, 5.0));
  REQUIRE(warnings.size() == 1);
  CHECK_THAT(warnings[0], Contains("TensorBoard log off for the rest of the run"));
  CHECK_THAT(warnings[0], Contains("not_a_folder"));
}

#ifdef BCPO_EXE
namespace {

bcpo::test::CommandResult bcpo_run(const std::string& args) {
  return bcpo::test::run_command("'" BCPO_EXE "' " + args);
}

// The native CartPole with BCPO (kl): every metrics.csv group (agent, encoder, bcpo) has rows.
std::string short_run(int total_steps) {
  return "train " BCPO_SOURCE_DIR
         "/configs/cartpole_sac.yaml encoder.name=kl encoder.hidden=[32,32] "
         "train.encoder_batch_size=32 train.encoder_pretrain_steps=20 train.encoder_updates=5 "
         "agent.actor_hidden=[32,32] agent.critic_hidden=[32,32] train.warmup_steps=300 "
         "train.batch_size=64 train.eval_every=1000 train.eval_episodes=2 "
         "train.eval_grid_episodes=1 --quiet train.total_steps=" +
         std::to_string(total_steps);
}

}  // namespace

TEST_CASE("tensorboard: every scalar of a run equals metrics.csv at its step", "[tensorboard]") {
  REQUIRE_TENSORBOARD_BUILD();
  const fs::path run = run_dir("run");
  const auto result = bcpo_run(short_run(2000) + " --out '" + run.string() + "'");
  INFO(result.output);
  REQUIRE(result.exit_code == 0);
  std::vector<std::string> stops;
  const auto points = bcpo::test::tensorboard_points(run, &stops, true);
  REQUIRE(stops == std::vector<std::string>{""});  // one file, ending on a record boundary

  // Every metrics.csv cell with a number, under its tag at its row's step; nothing else but
  // the evaluations.
  const auto rows = bcpo::test::read_csv_rows(run / "metrics.csv");
  REQUIRE(rows.size() > 5);
  const std::vector<std::string>& header = rows[0];
  std::map<std::pair<std::string, std::int64_t>, float> from_csv;
  const std::set<std::string> agent_columns{"critic_loss", "actor_loss", "alpha", "entropy", "q"};
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const std::int64_t step = std::stoll(rows[r][0]);
    for (std::size_t c = 1; c < header.size() && c < rows[r].size(); ++c) {
      if (rows[r][c].empty())
        continue;
      const double value = std::stod(rows[r][c]);
      if (!std::isfinite(value))
        continue;  // TensorBoard's charts draw no NaN: the log leaves those out
      const std::string tag = bcpo::tensorboard_tag(header[c], agent_columns.count(header[c]) > 0);
      from_csv[{tag, step}] = static_cast<float>(value);
    }
  }
  std::map<std::pair<std::string, std::int64_t>, float> from_tb;
  std::set<std::string> eval_tags;
  for (const auto& p : points) {
    if (p.tag.rfind("eval/", 0) == 0) {
      eval_tags.insert(p.tag);
      continue;
    }
    CHECK(from_tb.count({p.tag, p.step}) == 0);  // no step written twice
    from_tb[{p.tag, p.step}] = p.value;
  }
  // Compared point by point, so that a failure names the tag and step.
  for (const auto& [key, value] : from_csv) {
    INFO(key.first << " at step " << key.second);
    REQUIRE(from_tb.count(key) == 1);
    CHECK(from_tb.at(key) == value);
  }
  for (const auto& [key, value] : from_tb) {
    INFO(key.first << " at step " << key.second << " is in the log only");
    CHECK(from_csv.count(key) == 1);
  }
  CHECK(from_tb.count({"encoder/mi_estimate", std::stoll(rows.back()[0])}) == 1);
  CHECK(from_tb.count({"bcpo/beta", std::stoll(rows.back()[0])}) == 1);
  CHECK(eval_tags == std::set<std::string>{"eval/return", "eval/final_return",
                                           "eval/in_dist_return", "eval/ood_return"});

  // The first record is the file version; the session's start and end, the config as text.
  const fs::path file = fs::directory_iterator(run / "tb")->path();
  CHECK_THAT(file.filename().string(), Contains("events.out.tfevents."));
  const tb::EventFile events = tb::read_event_file(file);
  CHECK(events.events.front().file_version == "brain.Event:2");
  std::set<std::string> text_tags;
  int sessions_started = 0, sessions_ended = 0;
  for (const auto& e : events.events) {
    for (const auto& v : e.values) {
      if (v.plugin == "text")
        text_tags.insert(v.tag);
      if (v.tag == "_hparams_/session_start_info") {
        ++sessions_started;
        CHECK(v.hparams.at("encoder.name") == "kl");
        CHECK(v.hparams.at("train.total_steps") == "2000");
        CHECK_THAT(v.group, Contains("config-"));
      }
      if (v.tag == "_hparams_/session_end_info")
        sessions_ended += v.status == 1;
    }
  }
  CHECK(sessions_started == 1);
  CHECK(sessions_ended == 1);
  CHECK(text_tags == std::set<std::string>{"config", "eval/grid"});

  // bcpo tb names the run, its groups and the command that shows them.
  const auto shown = bcpo_run("tb '" + run.string() + "'");
  INFO(shown.output);
  CHECK(shown.exit_code == 0);
  CHECK_THAT(shown.output, Contains("1 run with a TensorBoard log"));
  CHECK_THAT(shown.output, Contains("to step 2000"));
  CHECK_THAT(shown.output, Contains("finished"));
  CHECK_THAT(shown.output, Contains("encoder/ ("));
  CHECK_THAT(shown.output, Contains("tensorboard --logdir " + run.string()));
}

TEST_CASE("tensorboard: train.tensorboard false writes no log, and the log changes no result",
          "[tensorboard]") {
  const fs::path run = run_dir("off"), logged = run_dir("on");
  const auto result =
      bcpo_run(short_run(1000) + " train.tensorboard=false --out '" + run.string() + "'");
  INFO(result.output);
  REQUIRE(result.exit_code == 0);
  CHECK_FALSE(fs::exists(run / "tb"));
  if (tb::available()) {
    REQUIRE(bcpo_run(short_run(1000) + " --out '" + logged.string() + "'").exit_code == 0);
    CHECK(fs::exists(logged / "tb"));
    CHECK(bcpo::test::read_file(run / "model" / "agent.state") ==
          bcpo::test::read_file(logged / "model" / "agent.state"));
    CHECK(bcpo::test::read_file(run / "model" / "encoder.state") ==
          bcpo::test::read_file(logged / "model" / "encoder.state"));
    CHECK(bcpo::test::read_file(run / "eval.csv") == bcpo::test::read_file(logged / "eval.csv"));
  }
  const auto shown = bcpo_run("tb '" + run.string() + "'");
  CHECK(shown.exit_code == 1);
  CHECK_THAT(shown.output, Contains("no TensorBoard log below it"));
  const auto missing = bcpo_run("tb '" + (run / "nowhere").string() + "'");
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, Contains("not a folder"));
}
#endif
