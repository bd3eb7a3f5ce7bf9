// The trainer's parts on their own: the context bins of the sufficiency check, metrics.csv's
// writer, and the progress reporter. The loop they serve is tested end to end in test_train and
// test_resume.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bcpo/context_bins.hpp"
#include "bcpo/metrics_log.hpp"
#include "bcpo/train_progress.hpp"
#include "run_command.hpp"

namespace fs = std::filesystem;

namespace {

bcpo::ContextFeature real_feature(const std::string& name, double low, double high) {
  bcpo::ContextFeature f;
  f.name = name;
  f.default_value = low;
  f.valid = {0.0, 100.0};
  f.train = {low, high};
  f.ood = {low, high};
  f.extreme = {low, high};
  return f;
}

bcpo::MetricsRow row(const std::string& step, std::vector<std::string> agent = {},
                     std::vector<std::string> encoder = {}) {
  return {{step, "1", "10", "5", "1.5", "100", "0"}, std::move(agent), std::move(encoder)};
}

const bcpo::MetricsHeader kHeader{{"kappa"}, {"critic_loss", "actor_loss"}, {"beta", "window"}};

}  // namespace

TEST_CASE("context bins cut the varied features' train ranges into about N cells") {
  SECTION("one varied feature: N bins, values at and past the edges in the edge bins") {
    const bcpo::ContextSpace space({real_feature("kappa", 0.75, 2.0)});
    const bcpo::ContextBins bins(space, 8);
    CHECK(bins.count() == 8);
    CHECK(bins.of(bcpo::Context{{0.75}}) == 0);
    CHECK(bins.of(bcpo::Context{{0.9}}) == 0);
    CHECK(bins.of(bcpo::Context{{0.95}}) == 1);
    CHECK(bins.of(bcpo::Context{{1.99}}) == 7);
    CHECK(bins.of(bcpo::Context{{2.0}}) == 7);
    CHECK(bins.fano_bound(0.1) == Approx(0.9 * std::log(8.0) - std::log(2.0)));
  }
  SECTION("three varied features share the cells; a fixed one adds none") {
    const bcpo::ContextSpace space({real_feature("a", 0, 1), real_feature("fixed", 1, 1),
                                    real_feature("b", 0, 1), real_feature("c", 0, 1)});
    const bcpo::ContextBins bins(space, 8);
    CHECK(bins.count() == 8);  // 2 x 2 x 2
    CHECK(bins.of(bcpo::Context{{0.1, 1, 0.1, 0.1}}) == 0);
    CHECK(bins.of(bcpo::Context{{0.9, 1, 0.1, 0.1}}) == 4);
    CHECK(bins.of(bcpo::Context{{0.9, 1, 0.9, 0.9}}) == 7);
  }
  SECTION("nothing varied: one bin, and a negative bound (no check can pass or fail on it)") {
    const bcpo::ContextSpace space({real_feature("kappa", 1, 1)});
    const bcpo::ContextBins bins(space, 8);
    CHECK(bins.count() == 1);
    CHECK(bins.of(bcpo::Context{{1.0}}) == 0);
    CHECK(bins.fano_bound(0.1) < 0);
  }
}

TEST_CASE("metrics.csv: rows wait for the header, are padded to it and resume without repeats") {
  const fs::path dir = bcpo::test::fresh_temp_dir("trainer_parts", "metrics");
  fs::create_directories(dir);
  const fs::path file = dir / "metrics.csv";
  bcpo::MetricsLog log(file);
  log.add(row("10"));  // a warm-up row: no metrics yet
  log.flush(kHeader, false);
  CHECK_FALSE(fs::exists(file));
  log.add(row("20", {"0.5", "-1"}, {"0.0001", "10"}));
  log.flush(kHeader, true);
  const std::string expected =
      "step,episode,return,length,context_kappa,steps_per_second,updates,critic_loss,actor_loss,"
      "beta,window\n"
      "10,1,10,5,1.5,100,0,,,,\n"
      "20,1,10,5,1.5,100,0,0.5,-1,0.0001,10\n";
  CHECK(bcpo::test::read_file(file) == expected);

  SECTION("a checkpoint's log cuts the rows written after it on resume") {
    bcpo::nn::ArchiveWriter out;
    log.save(out);
    const fs::path archive = dir / "log.bcpo";
    out.write_file(archive);
    log.add(row("30", {"0.4", "-2"}, {"0.0002", "10"}));
    log.flush(kHeader, true);
    CHECK(bcpo::test::read_file(file) != expected);

    bcpo::MetricsLog resumed(file);
    resumed.load(bcpo::nn::ArchiveReader::read_file(archive));
    resumed.truncate_to_checkpoint();
    CHECK(bcpo::test::read_file(file) == expected);
    resumed.add(row("30", {"0.4", "-2"}, {"0.0002", "10"}));
    resumed.flush(kHeader, true);  // the header is not written twice
    CHECK(bcpo::test::read_file(file) == expected + "30,1,10,5,1.5,100,0,0.4,-2,0.0002,10\n");
  }
}

TEST_CASE("metrics.csv: rows waiting for their header travel in a checkpoint, empty cells kept") {
  const fs::path dir = bcpo::test::fresh_temp_dir("trainer_parts", "pending");
  fs::create_directories(dir);
  bcpo::MetricsLog log(dir / "metrics.csv");
  log.add(row("10", {"", "1"}));
  bcpo::nn::ArchiveWriter out;
  log.save(out);
  out.write_file(dir / "log.bcpo");

  bcpo::MetricsLog resumed(dir / "metrics.csv");
  resumed.load(bcpo::nn::ArchiveReader::read_file(dir / "log.bcpo"));
  resumed.truncate_to_checkpoint();  // no file yet: nothing to cut
  resumed.flush(kHeader, true);
  CHECK(bcpo::test::read_file(dir / "metrics.csv") ==
        "step,episode,return,length,context_kappa,steps_per_second,updates,critic_loss,actor_loss,"
        "beta,window\n10,1,10,5,1.5,100,0,,1,,\n");
}

TEST_CASE("metrics.csv writes numbers with 6 digits and names what is not finite") {
  CHECK(bcpo::format_metric(1.0 / 3.0) == "0.333333");
  CHECK(bcpo::format_metric(123456789.0) == "1.23457e+08");
  CHECK(bcpo::format_metric(std::nan("")) == "nan");
  CHECK(bcpo::format_metric(-INFINITY) == "-inf");
}

TEST_CASE("the progress reporter: due by its interval, rates since the last report, an ETA") {
  std::vector<std::string> lines;
  bcpo::ProgressReporter reporter([&](const std::string& line) { lines.push_back(line); }, 10.0);
  CHECK_FALSE(reporter.due(5.0));
  CHECK(reporter.due(10.0));
  bcpo::TrainProgress p;
  p.step = 1000;
  p.total_steps = 4000;
  p.episodes = 7;
  p.elapsed_seconds = 10.0;
  p.last_return = NAN;
  p.mi_estimate = NAN;
  reporter.report(p, 500);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] == "step 1000/4000 (25%): 100 steps/s, 50 updates/s, ETA 30s, 7 episodes");
  CHECK_FALSE(reporter.due(15.0));

  bcpo::TrainProgress seen;
  reporter.set_report([&](const bcpo::TrainProgress& q) { seen = q; }, 2.0);
  CHECK(reporter.due(12.0));
  p.step = 1400;
  p.elapsed_seconds = 12.0;
  reporter.report(p, 900);
  CHECK(seen.steps_per_second == Approx(200.0));
  CHECK(seen.updates_per_second == Approx(200.0));
  CHECK(lines.size() == 1);  // the report replaces the lines
}

TEST_CASE("durations read as hours, minutes and seconds") {
  CHECK(bcpo::format_duration(42.4) == "42s");
  CHECK(bcpo::format_duration(185) == "3m05s");
  CHECK(bcpo::format_duration(3720) == "1h02m");
}
