// Tests of the infonce (contrastive information bottleneck) encoder: loading through the
// registry, its config, gradient sanity, learning a context from synthetic dynamics, encoding,
// the beta trade-off, checkpoints and refusals.
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "archive_edit.hpp"
#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/registry.hpp"
#include "infonce.hpp"

using bcpo::test::rewrite_without;

namespace {

using bcpo::ConfigNode;
using bcpo::EncoderArgs;
using bcpo::EncoderBatch;
using bcpo::Rng;
using bcpo::WindowBatch;
using bcpo::infonce::InfoNceEncoder;

template <class E, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  FAIL("the expected exception was not thrown");
  return {};
}

constexpr int kObs = 2, kAct = 1, kWindow = 10, kBins = 4;
constexpr double kActMin = 0.5;

bcpo::ContextSpace one_feature() {
  bcpo::ContextFeature f;
  f.name = "gain";
  f.default_value = 1.0;
  f.valid = {0.1, 5.0};
  f.train = {0.5, 2.0};
  f.ood = {0.25, 2.5};
  f.extreme = {0.1, 5.0};
  return bcpo::ContextSpace({f});
}

EncoderArgs args_for(int obs = kObs, int act = kAct, std::uint64_t seed = 1) {
  return EncoderArgs{obs, act, one_feature(), seed};
}

// The learning tests: a narrower trunk than the paper's [512, 512, 128] learns as well, faster.
const std::string kLearn = "hidden: [256, 256, 128]\nlr: 1e-3\n";
const std::string kSmall = "hidden: [128, 128]\nlr: 1e-3\n";

InfoNceEncoder make_nce(const EncoderArgs& args, const std::string& yaml = kSmall) {
  ConfigNode node = bcpo::parse_yaml("name: infonce\n" + yaml, "test.yaml");
  bcpo::validate_section(node, "encoder", bcpo::infonce::config_schema(),
                         "encoder plugin 'infonce'", {"name"});
  const bcpo::ConfigSection section(node, "encoder");
  return InfoNceEncoder(bcpo::infonce::options_from_config(section), args);
}

// One episode's first k steps under s' = s + dt (c a + noise), a = +-U(0.5, 1), s_0 ~ N(0, 0.5^2).
// Writes the flattened (s, a, s') steps of `length` steps (the rest zero) into column `col`.
struct Episode {
  std::vector<float> steps;  // k * (2 obs + act)
  std::vector<float> mask;
  float s[kObs], a[kAct], s_next[kObs];  // one transition of the episode
};

Episode simulate(double c, int length, Rng& rng) {
  const double dt = 0.5;
  const int width = 2 * kObs + kAct;
  Episode e;
  e.steps.assign(static_cast<std::size_t>(kWindow * width), 0.0f);
  e.mask.assign(kWindow, 0.0f);
  double s[kObs];
  for (double& x : s)
    x = 0.5 * rng.normal();
  const int pick = static_cast<int>(rng.below(static_cast<std::uint64_t>(length)));
  for (int t = 0; t < kWindow; ++t) {
    // |a| in [0.5, 1] with a random sign: every step carries the gain.
    const double a = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(kActMin, 1.0);
    double next[kObs];
    for (int i = 0; i < kObs; ++i)
      next[i] = s[i] + dt * (c * a + 0.05 * rng.normal());
    if (t < length) {
      float* step = &e.steps[static_cast<std::size_t>(t * width)];
      for (int i = 0; i < kObs; ++i) {
        step[i] = static_cast<float>(s[i]);
        step[kObs + kAct + i] = static_cast<float>(next[i]);
      }
      step[kObs] = static_cast<float>(a);
      e.mask[static_cast<std::size_t>(t)] = 1.0f;
      if (t == pick) {
        for (int i = 0; i < kObs; ++i) {
          e.s[i] = static_cast<float>(s[i]);
          e.s_next[i] = static_cast<float>(next[i]);
        }
        e.a[0] = static_cast<float>(a);
      }
    }
    for (int i = 0; i < kObs; ++i)
      s[i] = next[i];
  }
  return e;
}

double bin_value(int bin) {
  return 0.5 * (bin + 1);  // 0.5, 1, 1.5, 2
}

void put(const Episode& e, WindowBatch& w, Eigen::Index col) {
  for (std::size_t i = 0; i < e.steps.size(); ++i)
    w.steps(static_cast<Eigen::Index>(i), col) = e.steps[i];
  for (std::size_t i = 0; i < e.mask.size(); ++i)
    w.mask(static_cast<Eigen::Index>(i), col) = e.mask[i];
}

// A batch of n episodes with random bins; `partial` is the chance of a partial window.
EncoderBatch synthetic_batch(int n, Rng& rng, double partial = 0.2) {
  const int width = 2 * kObs + kAct;
  EncoderBatch b;
  for (WindowBatch* w : {&b.windows, &b.positives}) {
    w->steps.setZero(kWindow * width, n);
    w->mask.setZero(kWindow, n);
  }
  b.contexts.resize(1, n);
  b.context_bins.resize(n);
  b.num_bins = kBins;
  b.weights = Eigen::VectorXf::Ones(n);
  b.observations.resize(kObs, n);
  b.actions.resize(kAct, n);
  b.next_observations.resize(kObs, n);
  for (int j = 0; j < n; ++j) {
    const int bin = static_cast<int>(rng.below(kBins));
    const double c = bin_value(bin);
    const auto length = [&] {
      return rng.uniform() < partial ? 3 + static_cast<int>(rng.below(kWindow - 3)) : kWindow;
    };
    const Episode e = simulate(c, length(), rng);
    put(e, b.windows, j);
    put(simulate(c, length(), rng), b.positives, j);
    b.contexts(0, j) = static_cast<float>((c - 1.25) / 0.75);
    b.context_bins[j] = bin;
    for (int i = 0; i < kObs; ++i) {
      b.observations(i, j) = e.s[i];
      b.next_observations(i, j) = e.s_next[i];
    }
    b.actions(0, j) = e.a[0];
  }
  return b;
}

double metric(bcpo::MetricsView m, std::string_view name) {
  for (const auto& x : m) {
    if (x.name == name)
      return x.value;
  }
  FAIL("no metric " << name);
  return 0;
}

Eigen::MatrixXf encode_mean(bcpo::Encoder& enc, const WindowBatch& w) {
  Eigen::MatrixXf mean, log_std;
  enc.encode(w, Eigen::MatrixXf(), mean, log_std);
  return mean;
}

}  // namespace

TEST_CASE("infonce: loads through the registry with its defaults", "[infonce]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  ConfigNode n = bcpo::parse_yaml("name: infonce\n", "a.yaml");
  const auto enc = reg.make_encoder(n, args_for());
  REQUIRE(enc != nullptr);
  CHECK(enc->latent_dim() == 2);
  CHECK(enc->window_length() == 10);
  CHECK(enc->trainable());
  CHECK_FALSE(enc->uses_true_context());
  const auto text = [&](const char* key) {
    const ConfigNode* v = n.find(key);
    REQUIRE(v != nullptr);
    return v->text();
  };
  CHECK(std::stod(text("temperature")) == Approx(0.1));
  CHECK(text("contrast_on") == "sample");
  CHECK(text("norm") == "layernorm");
  CHECK(text("activation") == "gelu");
  const ConfigNode* h = n.find("hidden");
  REQUIRE(h != nullptr);
  REQUIRE(h->items().size() == 3);
  CHECK(h->items()[1].text() == "512");

  Rng rng(3);
  const EncoderBatch b = synthetic_batch(6, rng);
  Eigen::MatrixXf mean, log_std;
  enc->encode(b.windows, b.contexts, mean, log_std);
  CHECK(mean.rows() == 2);
  CHECK(mean.cols() == 6);
  CHECK(log_std.cols() == 6);
  const auto m = enc->update(b, 0.1, rng);
  for (const char* name : {"loss", "kl", "infonce", "mi_estimate", "context_accuracy",
                           "centroid_mi", "centroid_accuracy"})
    CHECK(std::isfinite(metric(m, name)));
  CHECK(metric(m, "mi_estimate") == Approx(std::log(6.0) - metric(m, "infonce")));
}

TEST_CASE("infonce: invalid hyperparameters are config errors naming the key", "[infonce]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto fails = [&](const std::string& yaml, const std::string& key) {
    ConfigNode n = bcpo::parse_yaml("name: infonce\n" + yaml, "a.yaml");
    const auto msg = message_of<bcpo::ConfigError>([&] { (void)reg.make_encoder(n, args_for()); });
    CHECK_THAT(msg, Catch::Contains(key) && Catch::Contains("a.yaml:2"));
  };
  fails("latent_dim: 0\n", "latent_dim");
  fails("window: 0\n", "window");
  fails("lr: 0\n", "lr");
  fails("lr: -1\n", "lr");
  fails("temperature: 0\n", "temperature");
  fails("contrast_on: both\n", "contrast_on");
  fails("hidden: [0]\n", "hidden");
  fails("decoder_target: context\n", "decoder_target");  // a kl key, unknown here
}

TEST_CASE("infonce: the loss decreases on a fixed batch", "[infonce]") {
  InfoNceEncoder enc = make_nce(args_for(), kSmall + "contrast_on: mean\n");
  Rng data(2), rng(3);
  const EncoderBatch b = synthetic_batch(64, data);
  double first = 0, last = 0;
  for (int i = 0; i < 60; ++i) {
    const double loss = metric(enc.update(b, 0.01, rng), "loss");
    if (i == 0)
      first = loss;
    last = loss;
  }
  INFO("first " << first << " last " << last);
  CHECK(last < first - 0.3);
}

struct Learned {
  double mi = 0, accuracy = 0, centroid_mi = 0, centroid_accuracy = 0;  // last 20 updates
  bcpo::nn::CentroidEstimate held;  // fresh episodes through encode()
};

Learned learn_context(std::uint64_t seed) {
  InfoNceEncoder enc = make_nce(args_for(kObs, kAct, seed), kLearn);
  Rng data(seed + 10), rng(seed + 11);
  Learned out;
  const int updates = 800;
  for (int i = 0; i < updates; ++i) {
    const auto m = enc.update(synthetic_batch(128, data), 1e-3, rng);
    if (i >= updates - 20) {
      out.mi += metric(m, "mi_estimate") / 20;
      out.accuracy += metric(m, "context_accuracy") / 20;
      out.centroid_mi += metric(m, "centroid_mi") / 20;
      out.centroid_accuracy += metric(m, "centroid_accuracy") / 20;
    }
  }
  const EncoderBatch test = synthetic_batch(512, data);
  bcpo::nn::CentroidMiEstimator estimator;
  out.held = estimator(encode_mean(enc, test.windows), test.context_bins, kBins);
  return out;
}

void check_learned(const Learned& r, std::uint64_t seed) {
  WARN("infonce seed " << seed << ": train mi_estimate " << r.mi << " context_accuracy "
                       << r.accuracy << " centroid_mi " << r.centroid_mi << " centroid_accuracy "
                       << r.centroid_accuracy << "; held-out centroid mi " << r.held.mi << " acc "
                       << r.held.accuracy);
  // Positives share the bin, not the episode: the InfoNCE bound saturates near log N, and the
  // positive rarely has the top logit among ~B/N windows of its bin (context_accuracy ~ N/B).
  CHECK(r.mi > 0.7 * std::log(4.0));
  CHECK(r.mi < std::log(4.0) + 0.2);
  CHECK(r.centroid_accuracy > 0.8);
  CHECK(r.held.mi > 0.7 * std::log(4.0));
  CHECK(r.held.accuracy > 0.8);
}

TEST_CASE("infonce: learns the context of synthetic dynamics", "[infonce]") {
  check_learned(learn_context(1), 1);
}

TEST_CASE("infonce: learns the context across seeds", "[infonce][slow]") {
  for (std::uint64_t seed : {2, 3, 4, 5})
    check_learned(learn_context(seed), seed);
}

TEST_CASE("infonce: encode is deterministic and handles partial windows", "[infonce]") {
  InfoNceEncoder enc = make_nce(args_for());
  Rng data(4), rng(5);
  enc.update(synthetic_batch(32, data), 0.1, rng);
  const EncoderBatch b = synthetic_batch(16, data, 0.5);
  Eigen::MatrixXf mean, log_std;
  enc.encode(b.windows, b.contexts, mean, log_std);
  const float* mean_data = mean.data();
  const Eigen::MatrixXf mean1 = mean, log_std1 = log_std;
  enc.encode(b.windows, b.contexts, mean, log_std);
  CHECK(mean == mean1);
  CHECK(log_std == log_std1);
  CHECK(mean.data() == mean_data);
  CHECK((log_std.array() >= -10.0f).all());
  CHECK((log_std.array() <= 2.0f).all());
  WindowBatch partial{b.windows.steps.col(0), b.windows.mask.col(0)};
  partial.steps.bottomRows(6 * (2 * kObs + kAct)).setZero();
  partial.mask.bottomRows(6).setZero();
  WindowBatch unmasked = partial;
  unmasked.mask.setOnes();
  CHECK(encode_mean(enc, partial).allFinite());
  CHECK(encode_mean(enc, partial) != encode_mean(enc, unmasked));
}

TEST_CASE("infonce: a large beta shrinks the KL", "[infonce]") {
  InfoNceEncoder small = make_nce(args_for());
  InfoNceEncoder large = make_nce(args_for());
  Rng data(8), r1(1), r2(1);
  double kl_small = 0, kl_large = 0;
  for (int i = 0; i < 80; ++i) {
    const EncoderBatch b = synthetic_batch(64, data);
    kl_small = metric(small.update(b, 1e-3, r1), "kl");
    kl_large = metric(large.update(b, 10.0, r2), "kl");
  }
  INFO("kl at beta 1e-3: " << kl_small << ", at beta 10: " << kl_large);
  CHECK(kl_large < 0.5 * kl_small);
  CHECK(kl_large < 0.5);
}

TEST_CASE("infonce: save and load round trip exactly", "[infonce]") {
  InfoNceEncoder a = make_nce(args_for(kObs, kAct, 1));
  Rng data(2), rng(3);
  for (int i = 0; i < 3; ++i)
    a.update(synthetic_batch(32, data), 0.1, rng);
  std::stringstream saved;
  a.save(saved);
  InfoNceEncoder b = make_nce(args_for(kObs, kAct, 99));
  const EncoderBatch test = synthetic_batch(20, data);
  REQUIRE(encode_mean(a, test.windows) != encode_mean(b, test.windows));
  b.load(saved);
  CHECK(b.update_count() == 3);
  CHECK(encode_mean(a, test.windows) == encode_mean(b, test.windows));
  const EncoderBatch next = synthetic_batch(32, data);
  Rng ua(7), ub(7);
  const auto ma = a.update(next, 0.1, ua);
  const std::vector<bcpo::Metric> copy(ma.begin(), ma.end());
  const auto mb = b.update(next, 0.1, ub);
  for (std::size_t i = 0; i < copy.size(); ++i)
    CHECK(mb[i].value == copy[i].value);
  CHECK(encode_mean(a, test.windows) == encode_mean(b, test.windows));
}

TEST_CASE("infonce: wrong shapes, a mismatched or damaged state are refused", "[infonce]") {
  InfoNceEncoder enc = make_nce(args_for());
  Rng data(2), rng(3);
  enc.update(synthetic_batch(16, data), 0.1, rng);
  const EncoderBatch test = synthetic_batch(8, data);
  const Eigen::MatrixXf before = encode_mean(enc, test.windows);
  const auto bad_update = [&](const std::function<void(EncoderBatch&)>& damage) {
    EncoderBatch b = synthetic_batch(16, data);
    damage(b);
    CHECK_THROWS_AS(enc.update(b, 0.1, rng), bcpo::Error);
    CHECK(enc.update_count() == 1);
  };
  bad_update([](EncoderBatch& b) { b.positives = WindowBatch{}; });
  bad_update([](EncoderBatch& b) {
    b.positives.steps.conservativeResize(Eigen::NoChange, 8);
    b.positives.mask.conservativeResize(Eigen::NoChange, 8);
  });
  bad_update([](EncoderBatch& b) { b.windows.steps.conservativeResize(10, Eigen::NoChange); });
  bad_update([](EncoderBatch& b) { b.weights.resize(2); });
  bad_update([](EncoderBatch& b) { b.context_bins[0] = -1; });
  CHECK(encode_mean(enc, test.windows) == before);

  InfoNceEncoder donor = make_nce(args_for(kObs, kAct, 5));
  donor.update(synthetic_batch(16, data), 0.1, rng);
  donor.update(synthetic_batch(16, data), 0.1, rng);
  std::stringstream good;
  donor.save(good);
  const std::string bytes = good.str();
  const auto rejected = [&](const std::string& state) {
    std::istringstream in(state);
    CHECK_THROWS_AS(enc.load(in), bcpo::Error);
    CHECK(encode_mean(enc, test.windows) == before);
    CHECK(enc.update_count() == 1);
  };
  for (const std::string& other : {std::string("latent_dim: 3\n"), std::string("window: 4\n"),
                                   std::string("hidden: [64]\n")}) {
    const std::string yaml = other.rfind("hidden", 0) == 0 ? "lr: 1e-3\n" + other : kSmall + other;
    InfoNceEncoder o = make_nce(args_for(), yaml);
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  {
    InfoNceEncoder o = make_nce(args_for(kObs, 2));
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  rejected(bytes.substr(0, bytes.size() / 2));
  std::string flipped = bytes;
  flipped[flipped.size() / 3] = static_cast<char>(flipped[flipped.size() / 3] ^ 0x01);
  rejected(flipped);
  rejected("");
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "infonce.updates"; }));
  rejected(rewrite_without(
      bytes, [](const std::string& n) { return n.rfind("infonce.adam.m.", 0) == 0; }));
  std::istringstream in(bytes);
  enc.load(in);
  CHECK(enc.update_count() == 2);
  CHECK(encode_mean(enc, test.windows) == encode_mean(donor, test.windows));
}

TEST_CASE("infonce: a non-finite loss is an error naming the loss and the update", "[infonce]") {
  InfoNceEncoder enc = make_nce(args_for());
  Rng data(2), rng(3);
  enc.update(synthetic_batch(16, data), 0.1, rng);
  const EncoderBatch test = synthetic_batch(8, data);
  const Eigen::MatrixXf before = encode_mean(enc, test.windows);
  EncoderBatch b = synthetic_batch(16, data);
  b.positives.steps(0, 3) = std::numeric_limits<float>::quiet_NaN();
  const auto msg = message_of<bcpo::Error>([&] { enc.update(b, 0.1, rng); });
  CHECK_THAT(msg, Catch::Contains("infonce") && Catch::Contains("update 1"));
  CHECK(enc.update_count() == 1);
  CHECK(encode_mean(enc, test.windows) == before);
}
