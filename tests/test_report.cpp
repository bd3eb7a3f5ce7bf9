// The statistics of bcpo report on constructed samples, against values computed by hand, and
// the numbers it reads from a run folder.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bcpo/report.hpp"

TEST_CASE("report: median, interquartile mean and mean of known samples") {
  CHECK(bcpo::median_of({3, 1, 2}) == 2.0);
  CHECK(bcpo::median_of({4, 1, 3, 2}) == 2.5);
  // n = 8: drop 2 at each end, the mean of 3, 4, 5, 6.
  CHECK(bcpo::interquartile_mean({8, 1, 7, 2, 6, 3, 5, 4}) == 4.5);
  // n = 5: drop 1 at each end (floor(5 / 4)): the outlier does not count.
  CHECK(bcpo::interquartile_mean({1, 2, 3, 4, 100}) == 3.0);
  // n = 3: nothing dropped, the mean.
  CHECK(bcpo::interquartile_mean({1, 2, 6}) == 3.0);
  CHECK(bcpo::mean_of({1, 2, 3, 4, 100}) == 22.0);
}

TEST_CASE("report: the stratified bootstrap interval of known samples") {
  // A constant sample: every resample has the same mean.
  const bcpo::Interval constant = bcpo::stratified_bootstrap({{5, 5, 5}}, bcpo::Statistic::mean);
  CHECK(constant.low == 5.0);
  CHECK(constant.high == 5.0);
  // {1, 1, 1, 2}: a resample's mean is 1 + K / 4 with K ~ Binomial(4, 1/4):
  // P(K = 0) = 0.316, P(K <= 2) = 0.949, P(K <= 3) = 0.996, so the 2.5% point is 1.0 and the
  // 97.5% point 1.75.
  const bcpo::Interval mean = bcpo::stratified_bootstrap({{1, 1, 1, 2}}, bcpo::Statistic::mean);
  CHECK(mean.low == 1.0);
  CHECK(mean.high == 1.75);
  // Strata are resampled separately: {0, 0} and {10, 10} always give the mean 5 (pooled
  // resampling would not).
  const bcpo::Interval strata =
      bcpo::stratified_bootstrap({{0, 0}, {10, 10}}, bcpo::Statistic::mean, 500, 3);
  CHECK(strata.low == 5.0);
  CHECK(strata.high == 5.0);
  // The same seed, the same interval; it contains the sample's own statistic here.
  const std::vector<std::vector<double>> sample{{1, 4, 2, 8, 5, 7}, {3, 9}};
  const auto a = bcpo::stratified_bootstrap(sample, bcpo::Statistic::iqm, 2000, 11);
  const auto b = bcpo::stratified_bootstrap(sample, bcpo::Statistic::iqm, 2000, 11);
  CHECK(a.low == b.low);
  CHECK(a.high == b.high);
  CHECK(a.low <= bcpo::interquartile_mean({1, 4, 2, 8, 5, 7, 3, 9}));
  CHECK(a.high >= bcpo::interquartile_mean({1, 4, 2, 8, 5, 7, 3, 9}));
}

TEST_CASE("read_run_metrics: summary, evaluations, steps to 80% and what bcpo embed measured") {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("bcpo_report_" + std::to_string(::getpid())) / "run";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto write = [&](const char* name, const std::string& text) {
    std::ofstream(dir / name) << text;
  };
  write("summary.json", R"({"final_eval_return": 100, "ood_return": 40, "evaluations": [)"
                        R"({"step": 1000, "mean_return": 50}, {"step": 2000, "mean_return": 85},)"
                        R"({"step": 3000, "mean_return": 100}]})");
  write("eval_summary.json", R"({"mujoco": {"ood": {"in_dist_return": 90, "ood_return": 41},)"
                             R"( "ood+z_from=2": {"in_dist_return": 60, "ood_return": null}}})");
  write("embedding_summary.json", R"({"grid": "ood", "within_fraction": 0.25, "features": {)"
                                  R"("kappa": {"probe_r2": 0.8, "pc1_rank_correlation": 0.9}}})");
  const auto m = bcpo::read_run_metrics(dir);
  CHECK(m.at("final_eval_return") == 100);
  CHECK(m.at("steps_to_80") == 2000);
  CHECK(m.at("ood_return@mujoco") == 41);
  CHECK(m.at("in_dist_return@mujoco/ood+z_from=2") == 60);
  CHECK(m.count("ood_return@mujoco/ood+z_from=2") == 0);  // null: not a number
  CHECK(m.at("embed_within_fraction") == 0.25);
  CHECK(m.at("embed_probe_r2.kappa") == Approx(0.8));
  CHECK(m.at("embed_rank_correlation.kappa") == Approx(0.9));

  // Steps to a fixed return: the first evaluation reaching it; never reached: the budget.
  write("summary.json",
        R"({"final_eval_return": 100, "total_steps": 5000, "evaluations": [)"
        R"({"step": 1000, "mean_return": 50}, {"step": 2000, "mean_return": 85}]})");
  const auto fixed = bcpo::read_run_metrics(dir, {"steps_to_return=50", "steps_to_return=60",
                                                  "steps_to_return=1e3", "final_eval_return"});
  CHECK(fixed.at("steps_to_return=50") == 1000);
  CHECK(fixed.at("steps_to_return=60") == 2000);
  CHECK(fixed.at("steps_to_return=1e3") == 5000);
  CHECK(bcpo::read_run_metrics(dir).count("steps_to_return=50") == 0);  // only when asked
  CHECK_THROWS_WITH(
      bcpo::read_run_metrics(dir, {"steps_to_return=high"}),
      Catch::Contains("--metric steps_to_return=high") && Catch::Contains("steps_to_return=1500"));

  // A summary emptied or replaced by a folder is an error naming it, not a run without metrics.
  write("summary.json", "");
  CHECK_THROWS_WITH(bcpo::read_run_metrics(dir),
                    Catch::Contains("summary.json: unreadable: not a summary"));
  fs::remove(dir / "summary.json");
  fs::create_directory(dir / "summary.json");
  CHECK_THROWS_WITH(bcpo::read_run_metrics(dir),
                    Catch::Contains("summary.json: unreadable: a folder"));
  fs::remove_all(dir.parent_path());
}
