#include <catch2/catch.hpp>

#include <sstream>

#include "bcpo/error.hpp"
#include "bcpo/replay.hpp"

using Catch::Matchers::Contains;

namespace {

// Stores an episode whose step t has observation (id, t), action (t), reward t.
void add_episode(bcpo::ReplayBuffer& buffer, int id, int length, bool terminated_at_end) {
  buffer.begin_episode(bcpo::Context{{static_cast<double>(id)}}, 0.5 + id);
  for (int t = 0; t < length; ++t) {
    const std::vector<float> s{static_cast<float>(id), static_cast<float>(t)};
    const std::vector<float> a{static_cast<float>(t)};
    const std::vector<float> s2{static_cast<float>(id), static_cast<float>(t + 1)};
    buffer.add(s, a, t, s2, terminated_at_end && t == length - 1);
  }
  buffer.end_episode();
}

}  // namespace

TEST_CASE("the buffer keeps whole episodes with their context and collection density") {
  bcpo::ReplayBuffer buffer(2, 1, 100);
  add_episode(buffer, 0, 5, true);
  add_episode(buffer, 1, 7, false);
  CHECK(buffer.size() == 12);
  REQUIRE(buffer.episode_count() == 2);
  const auto e = buffer.episode(1);
  CHECK(e.id == 1);
  CHECK(e.length == 7);
  CHECK(e.complete);
  CHECK(e.context.values == std::vector<double>{1.0});
  CHECK(e.sampler_probability == 1.5);
}

TEST_CASE("sampling is uniform over transitions and reports episode and step") {
  bcpo::ReplayBuffer buffer(2, 1, 1000);
  add_episode(buffer, 0, 10, true);
  add_episode(buffer, 1, 30, false);
  bcpo::Rng rng(3);
  bcpo::ReplaySample sample;
  int from_second = 0;
  const int draws = 400;
  for (int i = 0; i < draws / 40; ++i) {
    buffer.sample(40, rng, sample);
    for (int b = 0; b < 40; ++b) {
      const auto id = sample.episode_ids[b];
      const int t = sample.steps[b];
      // The stored transition is the one of that episode and step.
      REQUIRE(sample.batch.observations(0, b) == static_cast<float>(id));
      REQUIRE(sample.batch.observations(1, b) == static_cast<float>(t));
      REQUIRE(sample.batch.next_observations(1, b) == static_cast<float>(t + 1));
      REQUIRE(sample.batch.rewards[b] == static_cast<float>(t));
      if (id == 1)
        ++from_second;
    }
  }
  // 30 of 40 transitions belong to the second episode.
  CHECK(from_second == Approx(0.75 * draws).margin(0.08 * draws));
}

TEST_CASE("truncation is stored as not terminated, termination as terminated") {
  bcpo::ReplayBuffer buffer(2, 1, 100);
  add_episode(buffer, 0, 3, true);   // ends in a terminal state
  add_episode(buffer, 1, 3, false);  // cut by the time limit
  bcpo::Rng rng(1);
  bcpo::ReplaySample sample;
  bool saw_terminal = false, saw_truncated_end = false;
  for (int i = 0; i < 50; ++i) {
    buffer.sample(6, rng, sample);
    for (int b = 0; b < 6; ++b) {
      const bool last = sample.steps[b] == 2;
      const float terminated = sample.batch.terminated[b];
      if (sample.episode_ids[b] == 0 && last) {
        CHECK(terminated == 1.0f);
        saw_terminal = true;
      } else {
        CHECK(terminated == 0.0f);
        if (last)
          saw_truncated_end = true;
      }
    }
  }
  CHECK(saw_terminal);
  CHECK(saw_truncated_end);
}

TEST_CASE("a full buffer evicts whole episodes, oldest first, never the current one") {
  bcpo::ReplayBuffer buffer(2, 1, 20);
  add_episode(buffer, 0, 8, true);
  add_episode(buffer, 1, 8, true);
  add_episode(buffer, 2, 8, true);  // needs room: episode 0 goes
  CHECK(buffer.size() == 16);
  CHECK(buffer.episode(0).id == 1);
  CHECK_THROWS_WITH(buffer.index_of(0), Contains("episode 0 is not stored"));
  // An episode longer than the capacity cannot be kept whole.
  buffer.begin_episode(bcpo::Context{{9.0}}, 1.0);
  const std::vector<float> s{0, 0}, a{0};
  for (int t = 0; t < 20; ++t)
    buffer.add(s, a, 0, s, false);
  CHECK(buffer.episode_count() == 1);
  CHECK_THROWS_WITH(buffer.add(s, a, 0, s, false), Contains("exceeds the capacity"));
}

TEST_CASE("windows hold the first k steps as (s, a, s') with a mask, zero-padded") {
  bcpo::ReplayBuffer buffer(2, 1, 100);
  add_episode(buffer, 0, 3, true);
  bcpo::WindowBatch w;
  const int k = 5, step = 2 * 2 + 1;
  w.steps.resize(k * step, 2);
  w.mask.resize(k, 2);
  buffer.fill_window(0, k, 100, w, 0);  // the whole (short) episode
  buffer.fill_window(0, k, 2, w, 1);    // a partial window: only 2 steps seen so far
  CHECK(w.mask.col(0).sum() == 3);
  CHECK(w.mask.col(1).sum() == 2);
  // Step 1 of the first column: s = (0, 1), a = 1, s' = (0, 2).
  CHECK(w.steps(1 * step + 1, 0) == 1.0f);
  CHECK(w.steps(1 * step + 2, 0) == 1.0f);
  CHECK(w.steps(1 * step + 4, 0) == 2.0f);
  CHECK(w.steps.col(0).segment(3 * step, 2 * step).isZero());
  CHECK(w.steps.col(1).segment(2 * step, 3 * step).isZero());
  // A window starting at step 1: its first slot is the episode's step 1; 2 steps remain.
  buffer.fill_window(0, k, 100, w, 1, 1);
  CHECK(w.mask.col(1).sum() == 2);
  CHECK(w.steps(0 * step + 1, 1) == 1.0f);
  CHECK(w.steps(0 * step + 4, 1) == 2.0f);
  // Past the end: an empty window, not a read out of bounds.
  buffer.fill_window(0, k, 100, w, 1, 7);
  CHECK(w.mask.col(1).sum() == 0);
  CHECK_THROWS_AS(buffer.fill_window(0, k, 100, w, 1, -1), bcpo::Error);
}

TEST_CASE("bad use of the buffer is an error, not a crash") {
  bcpo::ReplayBuffer buffer(2, 1, 10);
  const std::vector<float> s{0, 0}, a{0}, wrong{0};
  CHECK_THROWS_WITH(buffer.add(s, a, 0, s, false), Contains("outside an episode"));
  buffer.begin_episode(bcpo::Context{}, 1.0);
  CHECK_THROWS_WITH(buffer.add(wrong, a, 0, s, false),
                    Contains("observation size 1 (next 2)") && Contains("holds observations of 2"));
  CHECK_THROWS_WITH(buffer.begin_episode(bcpo::Context{}, 1.0), Contains("still being collected"));
  bcpo::Rng rng(1);
  bcpo::ReplaySample sample;
  CHECK_THROWS_WITH(buffer.sample(4, rng, sample), Contains("holds 0"));
  CHECK_THROWS_AS(bcpo::ReplayBuffer(2, 1, 0), bcpo::Error);
}

TEST_CASE("the buffer saves and loads exactly") {
  bcpo::ReplayBuffer buffer(2, 1, 100);
  add_episode(buffer, 0, 4, true);
  add_episode(buffer, 1, 6, false);
  bcpo::nn::ArchiveWriter writer;
  buffer.save(writer, "replay");
  std::stringstream bytes;
  writer.write(bytes);
  const auto reader = bcpo::nn::ArchiveReader::read(bytes, "buffer.bin");
  bcpo::ReplayBuffer copy(2, 1, 100);
  copy.load(reader, "replay");
  CHECK(copy.size() == 10);
  CHECK(copy.episode(1).context.values == std::vector<double>{1.0});
  bcpo::Rng r1(5), r2(5);
  bcpo::ReplaySample a, b;
  buffer.sample(8, r1, a);
  copy.sample(8, r2, b);
  CHECK(a.batch.observations == b.batch.observations);
  CHECK(a.episode_ids == b.episode_ids);
  bcpo::ReplayBuffer other(3, 1, 100);
  CHECK_THROWS_WITH(other.load(reader, "replay"), Contains("another environment"));
}
