// bcpo/testing.hpp, the SDK's save()/load() checks for plugin authors: they pass for a plugin
// that restores its whole state and name what differs for one that does not.
#include <catch2/catch.hpp>

#include <istream>
#include <ostream>

#include "bcpo/testing.hpp"

using Catch::Matchers::Contains;

namespace {

// A one-weight agent with a momentum term; `forget_momentum` leaves it out of save(), the slip
// the checks exist for.
class ToyAgent final : public bcpo::Agent {
 public:
  explicit ToyAgent(bool forget_momentum) : forget_momentum_(forget_momentum) {}

  void act(std::span<const float> observation, std::span<const float>, bool deterministic,
           bcpo::Rng& rng, std::span<float> action) override {
    action[0] =
        weight_ * observation[0] + (deterministic ? 0.0f : 0.1f * static_cast<float>(rng.normal()));
  }
  bcpo::MetricsView update(const bcpo::TransitionBatch& batch, bcpo::Rng& rng) override {
    momentum_ = 0.9f * momentum_ + batch.rewards.mean() + 0.01f * static_cast<float>(rng.normal());
    weight_ += 0.1f * momentum_;
    ++updates_;
    metrics_[0].value = weight_;
    return metrics_;
  }
  std::int64_t update_count() const override { return updates_; }
  void save(std::ostream& out) const override {
    out.write(reinterpret_cast<const char*>(&weight_), sizeof weight_);
    out.write(reinterpret_cast<const char*>(&updates_), sizeof updates_);
    if (!forget_momentum_)
      out.write(reinterpret_cast<const char*>(&momentum_), sizeof momentum_);
  }
  void load(std::istream& in) override {
    in.read(reinterpret_cast<char*>(&weight_), sizeof weight_);
    in.read(reinterpret_cast<char*>(&updates_), sizeof updates_);
    if (!forget_momentum_)
      in.read(reinterpret_cast<char*>(&momentum_), sizeof momentum_);
  }

 private:
  bool forget_momentum_;
  float weight_ = 0.5f, momentum_ = 0.0f;
  std::int64_t updates_ = 0;
  bcpo::Metric metrics_[1] = {{"weight", 0.0}};
};

// A sampler over [0, 1] that favours where returns were high; `count_saves` makes save() change
// it (a mutable counter written out), the other slip.
class ToySampler final : public bcpo::ContextSampler {
 public:
  explicit ToySampler(bool count_saves) : count_saves_(count_saves) {}

  bcpo::Context sample(bcpo::Rng& rng) override {
    return {{rng.uniform() < 0.5 ? 0.5 * rng.uniform() : 0.5 + 0.5 * rng.uniform()}};
  }
  void observe(const bcpo::Context& c, double episode_return) override {
    (c.values[0] < 0.5 ? low_ : high_) += episode_return;
  }
  double probability(const bcpo::Context&) const override { return 1.0; }
  void save(std::ostream& out) const override {
    if (count_saves_)
      ++saves_;
    out << low_ << ' ' << high_ << ' ' << saves_ << '\n';
  }
  void load(std::istream& in) override { in >> low_ >> high_ >> saves_; }

 private:
  bool count_saves_;
  double low_ = 0, high_ = 0;
  mutable int saves_ = 0;
};

bcpo::TransitionBatch toy_batch() {
  bcpo::TransitionBatch b;
  b.observations = Eigen::MatrixXf::Random(1, 8);
  b.next_observations = Eigen::MatrixXf::Random(1, 8);
  b.actions = Eigen::MatrixXf::Random(1, 8);
  b.rewards = Eigen::VectorXf::Random(8).array() + 1.0f;
  b.terminated = Eigen::VectorXf::Zero(8);
  b.latents.resize(0, 8);
  return b;
}

std::string joined(const std::vector<std::string>& problems) {
  std::string s;
  for (const auto& p : problems)
    s += p + "\n";
  return s;
}

}  // namespace

TEST_CASE("sdk testing: an agent that restores its state passes, one that forgets fails") {
  const bcpo::TransitionBatch batch = toy_batch();
  for (const bool forget : {false, true}) {
    ToyAgent used(forget), fresh(forget);
    bcpo::Rng rng(3);
    for (int i = 0; i < 5; ++i)
      used.update(batch, rng);
    const auto problems = bcpo::testing::agent_round_trip_problems(used, fresh, batch);
    INFO(joined(problems));
    if (!forget) {
      CHECK(problems.empty());
    } else {
      // After load() it acts alike; the next update shows the momentum left out of save().
      CHECK_THAT(joined(problems), Contains("update(): metric 'weight'") &&
                                       Contains("after the same update(), the two save() "
                                                "different bytes") &&
                                       Contains("after update(), deterministic actions differ") &&
                                       !Contains("after load()"));
    }
  }
}

TEST_CASE("sdk testing: a sampler whose save() changes it is named") {
  for (const bool count_saves : {false, true}) {
    ToySampler used(count_saves), fresh(count_saves);
    used.observe({{0.2}}, 5.0);
    const auto problems =
        bcpo::testing::sampler_round_trip_problems(used, fresh, {{{0.2}}, {{0.8}}});
    INFO(joined(problems));
    if (!count_saves)
      CHECK(problems.empty());
    else
      CHECK_THAT(joined(problems), Contains("save() called twice wrote different bytes"));
  }
}
