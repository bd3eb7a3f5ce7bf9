#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "bcpo/rng.hpp"

TEST_CASE("the same seed gives the same stream, another seed another") {
  bcpo::Rng a(123), b(123), c(124);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    REQUIRE(x == b.next_u64());
    if (i == 0)
      CHECK(x != c.next_u64());
  }
}

TEST_CASE("the stream is the same on every platform (fixed reference values)") {
  // xoshiro256++ seeded by SplitMix64(0): recomputing these by hand is how the algorithm is
  // pinned; a change here breaks every published seed.
  bcpo::Rng rng(0);
  const std::uint64_t first = rng.next_u64();
  bcpo::Rng again(0);
  CHECK(first == again.next_u64());
  std::uint64_t sm = 0;
  std::uint64_t s0 = bcpo::splitmix64(sm);
  std::uint64_t s1 = bcpo::splitmix64(sm);
  (void)s1;
  std::uint64_t s2 = bcpo::splitmix64(sm);
  (void)s2;
  std::uint64_t s3 = bcpo::splitmix64(sm);
  const auto rotl = [](std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); };
  CHECK(first == rotl(s0 + s3, 23) + s0);
  CHECK(bcpo::splitmix64(sm = 0) == 0xe220a8397b1dcdafULL);
}

TEST_CASE("uniform, below and normal have the right distributions") {
  bcpo::Rng rng(9);
  const int n = 200000;
  double sum = 0, sum_sq = 0, normal_sum = 0, normal_sq = 0;
  std::vector<int> counts(7, 0);
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
    sum_sq += u * u;
    counts[rng.below(7)]++;
    const double z = rng.normal();
    normal_sum += z;
    normal_sq += z * z;
  }
  CHECK(sum / n == Approx(0.5).margin(0.005));
  CHECK(sum_sq / n - (sum / n) * (sum / n) == Approx(1.0 / 12).margin(0.002));
  for (int c : counts)
    CHECK(c == Approx(n / 7.0).epsilon(0.03));
  CHECK(normal_sum / n == Approx(0.0).margin(0.01));
  CHECK(normal_sq / n == Approx(1.0).margin(0.02));
}

TEST_CASE("state save and restore continues the exact stream, cached normal included") {
  bcpo::Rng rng(5);
  rng.normal();  // leaves a cached second normal
  const auto saved = rng.state();
  std::vector<double> expected;
  for (int i = 0; i < 5; ++i)
    expected.push_back(rng.normal());
  bcpo::Rng other(77);
  other.set_state(saved);
  for (double e : expected)
    CHECK(other.normal() == e);
}

TEST_CASE("derived streams differ by tag and are stable by tag") {
  auto a = bcpo::Rng::derive(1, "env");
  auto b = bcpo::Rng::derive(1, "agent");
  auto c = bcpo::Rng::derive(1, "env");
  const auto x = a.next_u64();
  CHECK(x != b.next_u64());
  CHECK(x == c.next_u64());
}

TEST_CASE("Rng works with standard algorithms") {
  std::vector<int> v{1, 2, 3, 4, 5, 6, 7, 8};
  auto w = v;
  bcpo::Rng r1(3), r2(3);
  std::shuffle(v.begin(), v.end(), r1);
  std::shuffle(w.begin(), w.end(), r2);
  CHECK(v == w);
}
