#pragma once
// The one random number generator of the framework. Every stochastic component (env resets,
// samplers, exploration, minibatches, initialisation) draws from an Rng derived from the run's
// seed, so a run is reproducible from its seed on any platform: the algorithms (xoshiro256++,
// SplitMix64 seeding, Box-Muller normals) are written here rather than taken from <random>,
// whose distributions differ between standard libraries.
#include <array>
#include <cstdint>
#include <limits>

namespace bcpo {

class Rng {
 public:
  using result_type = std::uint64_t;

  // The full state, for checkpoints: restoring it continues the exact same stream.
  struct State {
    std::array<std::uint64_t, 4> words{};
    bool has_cached_normal = false;
    double cached_normal = 0.0;
    friend bool operator==(const State&, const State&) = default;
  };

  explicit Rng(std::uint64_t seed = 0);

  // Makes an independent stream for a named purpose (e.g. derive(seed, "env")): the same seed
  // and tag always give the same stream, different tags give unrelated streams.
  static Rng derive(std::uint64_t seed, const char* tag);
  // An independent child stream; advances this generator once.
  Rng split();

  std::uint64_t next_u64();
  result_type operator()() { return next_u64(); }
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  // Uniform in [0, 1) with 53 random bits.
  double uniform();
  // Uniform in [low, high).
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  // Uniform integer in [0, n), unbiased (Lemire's method). n must be > 0.
  std::uint64_t below(std::uint64_t n);
  // Standard normal.
  double normal();
  double normal(double mean, double stddev) { return mean + stddev * normal(); }

  State state() const;
  void set_state(const State& state);

 private:
  std::array<std::uint64_t, 4> words_{};
  bool has_cached_normal_ = false;
  double cached_normal_ = 0.0;
};

// SplitMix64 step: used to expand seeds; exposed for hashing seeds with tags.
std::uint64_t splitmix64(std::uint64_t& state);

}  // namespace bcpo
