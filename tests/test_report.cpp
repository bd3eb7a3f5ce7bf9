// The statistics of bcpo report on constructed samples, against values computed by hand.
#include <catch2/catch.hpp>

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
