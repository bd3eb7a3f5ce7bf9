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

#include "agent_checks.hpp"
#include "archive_edit.hpp"
#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/nn/serialize.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/testing.hpp"
#include "infonce.hpp"
#include "synthetic_windows.hpp"

using bcpo::test::rewrite_without;
using namespace bcpo::test::synthetic;

namespace {

using bcpo::ConfigNode;
using bcpo::EncoderArgs;
using bcpo::EncoderBatch;
using bcpo::Rng;
using bcpo::WindowBatch;
using bcpo::infonce::InfoNceEncoder;

// The learning tests: a narrower trunk than the paper's [512, 512, 128] learns as well, faster.
const std::string kLearn = "hidden: [256, 256, 128]\nlr: 1e-3\n";
const std::string kSmall = "hidden: [128, 128]\nlr: 1e-3\n";

InfoNceEncoder make_nce(const EncoderArgs& args, const std::string& yaml = kSmall) {
  return bcpo::test::plugin_from_yaml("encoder", "infonce", bcpo::infonce::config_schema(), yaml,
                                      [&](const bcpo::ConfigSection& section) {
                                        return InfoNceEncoder(
                                            bcpo::infonce::options_from_config(section), args);
                                      });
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
  // The trainer's I(C;Z) is the centroid estimate, comparable with kl's.
  CHECK(m.mi_estimate == metric(m, "centroid_mi"));
  CHECK(m.loss == metric(m, "loss"));
  CHECK(m.rate == metric(m, "kl"));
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
  const std::vector<bcpo::Metric> copy(ma.metrics.begin(), ma.metrics.end());
  const auto mb = b.update(next, 0.1, ub);
  for (std::size_t i = 0; i < copy.size(); ++i)
    CHECK(mb.metrics[i].value == copy[i].value);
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

TEST_CASE("infonce: the SDK's round-trip check finds no difference", "[infonce]") {
  InfoNceEncoder used = make_nce(args_for(kObs, kAct, 1));
  Rng data(2), rng(3);
  for (int i = 0; i < 3; ++i)
    used.update(synthetic_batch(32, data), 0.1, rng);
  InfoNceEncoder fresh = make_nce(args_for(kObs, kAct, 99));
  const auto problems =
      bcpo::testing::encoder_round_trip_problems(used, fresh, synthetic_batch(32, data), 0.1);
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}
