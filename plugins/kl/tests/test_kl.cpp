// Tests of the kl (variational information bottleneck) encoder: loading through the registry, its
// config, gradient sanity, learning a context from synthetic dynamics, partial windows, encoding,
// the beta trade-off, the next-state decoder, checkpoints and refusals.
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
#include "kl.hpp"
#include "next_state_delta.hpp"
#include "synthetic_windows.hpp"

using bcpo::test::rewrite_without;
using namespace bcpo::test::synthetic;

namespace {

using bcpo::ConfigNode;
using bcpo::EncoderArgs;
using bcpo::EncoderBatch;
using bcpo::Rng;
using bcpo::WindowBatch;
using bcpo::kl::KlEncoder;

// The learning tests: a narrower trunk than the paper's [512, 512, 128] learns as well, faster.
// Clipping the gradient norm makes the escape from the early plateau (the decoder fitting the
// marginal of c) reliable across seeds.
const std::string kLearn =
    "hidden: [256, 256, 128]\ndecoder_hidden: [64, 64]\nlr: 1e-3\nmax_grad_norm: 1\n";
const std::string kSmall = "hidden: [128, 128]\ndecoder_hidden: [64, 64]\nlr: 1e-3\n";

KlEncoder make_kl(const EncoderArgs& args, const std::string& yaml = kSmall) {
  return bcpo::test::plugin_from_yaml(
      "encoder", "kl", bcpo::kl::config_schema(), yaml, [&](const bcpo::ConfigSection& section) {
        return KlEncoder(bcpo::kl::options_from_config(section), args);
      });
}

}  // namespace

TEST_CASE("kl: loads through the registry with its defaults", "[kl]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  ConfigNode n = bcpo::parse_yaml("name: kl\n", "a.yaml");
  const auto enc = reg.make_encoder(n, args_for());
  REQUIRE(enc != nullptr);
  CHECK(enc->latent_dim() == 2);
  CHECK(enc->window_length() == 10);
  CHECK(enc->trainable());
  CHECK_FALSE(enc->uses_true_context());
  const auto text = [&](const char* key) {
    const ConfigNode* v = n.find(key);
    REQUIRE(v != nullptr);
    return v->is_scalar() ? v->text() : v->describe();
  };
  CHECK(text("decoder_target") == "context");
  CHECK(text("norm") == "layernorm");
  CHECK(text("activation") == "gelu");
  CHECK(std::stod(text("lr")) == Approx(3e-4));
  const ConfigNode* h = n.find("hidden");
  REQUIRE(h != nullptr);
  REQUIRE(h->items().size() == 3);
  CHECK(h->items()[0].text() == "512");
  CHECK(h->items()[2].text() == "128");
  const ConfigNode* dh = n.find("decoder_hidden");
  REQUIRE(dh != nullptr);
  REQUIRE(dh->items().size() == 2);
  CHECK(dh->items()[0].text() == "256");

  Rng rng(3);
  const EncoderBatch b = synthetic_batch(5, rng);
  Eigen::MatrixXf mean, log_std;
  enc->encode(b.windows, b.contexts, mean, log_std);
  CHECK(mean.rows() == 2);
  CHECK(mean.cols() == 5);
  CHECK(log_std.rows() == 2);
  CHECK(mean.allFinite());
  const auto m = enc->update(b, 0.1, rng);
  for (const char* name : {"loss", "kl", "nll", "mi_estimate", "context_accuracy"})
    CHECK(std::isfinite(metric(m, name)));
  // The typed fields the trainer reads are the named ones.
  CHECK(m.loss == metric(m, "loss"));
  CHECK(m.rate == metric(m, "kl"));
  CHECK(m.mi_estimate == metric(m, "mi_estimate"));
}

TEST_CASE("kl: invalid hyperparameters are config errors naming the key", "[kl]") {
  bcpo::Registry reg({{BCPO_TEST_PLUGIN_DIR, "build tree"}});
  const auto fails = [&](const std::string& yaml, const std::string& key) {
    ConfigNode n = bcpo::parse_yaml("name: kl\n" + yaml, "a.yaml");
    const auto msg = message_of<bcpo::ConfigError>([&] { (void)reg.make_encoder(n, args_for()); });
    CHECK_THAT(msg, Catch::Contains(key) && Catch::Contains("a.yaml:2"));
  };
  fails("latent_dim: 0\n", "latent_dim");
  fails("window: 0\n", "window");
  fails("lr: 0\n", "lr");
  fails("lr: -1e-3\n", "lr");
  fails("decoder_target: reward\n", "decoder_target");
  fails("decoder_hidden: [0]\n", "decoder_hidden");
  fails("norm: batchnorm\n", "norm");
  fails("max_grad_norm: -1\n", "max_grad_norm");
  fails("latnt_dim: 3\n", "latent_dim");
  // The context target needs context features.
  ConfigNode n = bcpo::parse_yaml("name: kl\n" + kSmall, "a.yaml");
  CHECK_THROWS_AS(reg.make_encoder(n, EncoderArgs{2, 1, bcpo::ContextSpace(), 1}), bcpo::Error);
  ConfigNode ns = bcpo::parse_yaml("name: kl\ndecoder_target: next_state\n" + kSmall, "a.yaml");
  CHECK_NOTHROW(reg.make_encoder(ns, EncoderArgs{2, 1, bcpo::ContextSpace(), 1}));
}

TEST_CASE("kl: the loss decreases on a fixed batch", "[kl]") {
  KlEncoder enc = make_kl(args_for());
  Rng data(2), rng(3);
  const EncoderBatch b = synthetic_batch(64, data);
  double first = 0, last = 0;
  for (int i = 0; i < 60; ++i) {
    Rng step_rng(7);  // the same noise each step: a deterministic objective
    const double loss = metric(enc.update(b, 0.01, step_rng), "loss");
    if (i == 0)
      first = loss;
    last = loss;
  }
  CHECK(last < first - 0.2);
  CHECK(enc.update_count() == 60);
}

struct Learned {
  double mi = 0, accuracy = 0;      // the update metrics, averaged over the last 20 updates
  bcpo::nn::CentroidEstimate held;  // fresh episodes through encode() and the same estimator
};

// 1500 updates of batch 128 on s' = s + dt (c a + noise), c in {0.5, 1, 1.5, 2}.
Learned learn_context(std::uint64_t seed) {
  KlEncoder enc = make_kl(args_for(kObs, kAct, seed), kLearn);
  Rng data(seed + 10), rng(seed + 11);
  Learned out;
  const int updates = 1500;
  for (int i = 0; i < updates; ++i) {
    const auto m = enc.update(synthetic_batch(128, data), 1e-3, rng);
    if (i >= updates - 20) {
      out.mi += metric(m, "mi_estimate") / 20;
      out.accuracy += metric(m, "context_accuracy") / 20;
    }
  }
  const EncoderBatch test = synthetic_batch(512, data);
  bcpo::nn::CentroidMiEstimator estimator;
  out.held = estimator(encode_mean(enc, test.windows), test.context_bins, kBins);
  return out;
}

void check_learned(const Learned& r, std::uint64_t seed) {
  INFO("seed " << seed << ": train mi " << r.mi << " acc " << r.accuracy << "; held-out mi "
               << r.held.mi << " acc " << r.held.accuracy << "; log 4 = " << std::log(4.0));
  WARN("kl seed " << seed << ": train mi " << r.mi << " acc " << r.accuracy << "; held-out mi "
                  << r.held.mi << " acc " << r.held.accuracy);
  CHECK(r.mi > 0.7 * std::log(4.0));
  CHECK(r.accuracy > 0.8);
  CHECK(r.held.mi > 0.7 * std::log(4.0));
  CHECK(r.held.accuracy > 0.8);
}

TEST_CASE("kl: learns the context of synthetic dynamics", "[kl]") {
  check_learned(learn_context(1), 1);
}

TEST_CASE("kl: learns the context across seeds", "[kl][slow]") {
  for (std::uint64_t seed : {2, 3, 4, 5})
    check_learned(learn_context(seed), seed);
}

TEST_CASE("kl: encode is deterministic, is the mean, and handles partial windows", "[kl]") {
  KlEncoder enc = make_kl(args_for());
  Rng data(4), rng(5);
  enc.update(synthetic_batch(32, data), 0.1, rng);
  const EncoderBatch b = synthetic_batch(16, data, 0.5);
  Eigen::MatrixXf mean, log_std;
  enc.encode(b.windows, b.contexts, mean, log_std);
  const float* mean_data = mean.data();
  const float* log_std_data = log_std.data();
  const Eigen::MatrixXf mean1 = mean, log_std1 = log_std;
  enc.encode(b.windows, b.contexts, mean, log_std);
  CHECK(mean == mean1);
  CHECK(log_std == log_std1);
  CHECK(mean.data() == mean_data);  // no reallocation for the same batch size
  CHECK(log_std.data() == log_std_data);
  CHECK((log_std.array() >= -10.0f).all());
  CHECK((log_std.array() <= 2.0f).all());
  // The contexts argument is not read.
  Eigen::MatrixXf mean2, log_std2;
  enc.encode(b.windows, Eigen::MatrixXf::Constant(1, 16, 0.7f), mean2, log_std2);
  CHECK(mean2 == mean1);
  // A column alone encodes like in a batch (no coupling across samples).
  WindowBatch one{b.windows.steps.col(3), b.windows.mask.col(3)};
  CHECK((encode_mean(enc, one).col(0) - mean1.col(3)).cwiseAbs().maxCoeff() < 1e-5f);

  // Partial windows: finite, and the mask matters (a zero-padded window with a full mask differs).
  WindowBatch partial = one;
  partial.steps.bottomRows(5 * (2 * kObs + kAct)).setZero();
  partial.mask.bottomRows(5).setZero();
  WindowBatch unmasked = partial;
  unmasked.mask.setOnes();
  const Eigen::MatrixXf p = encode_mean(enc, partial);
  CHECK(p.allFinite());
  CHECK(p != encode_mean(enc, unmasked));
  // A window of zero length still encodes.
  WindowBatch empty = partial;
  empty.steps.setZero();
  empty.mask.setZero();
  CHECK(encode_mean(enc, empty).allFinite());
}

TEST_CASE("kl: a large beta shrinks the KL", "[kl]") {
  KlEncoder small = make_kl(args_for());
  KlEncoder large = make_kl(args_for());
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

TEST_CASE("kl: the next_state decoder target trains", "[kl]") {
  KlEncoder enc = make_kl(args_for(), kSmall + "decoder_target: next_state\n");
  Rng data(9), rng(10);
  double first = 0, last = 0;
  for (int i = 0; i < 150; ++i) {
    const double nll = metric(enc.update(synthetic_batch(64, data), 1e-3, rng), "nll");
    if (i < 10)
      first += nll / 10;
    if (i >= 140)
      last += nll / 10;
  }
  INFO("nll first " << first << " last " << last);
  CHECK(last < first - 0.5);
  // The next-state target needs no context labels.
  EncoderBatch b = synthetic_batch(16, data);
  b.contexts.resize(0, 0);
  CHECK_NOTHROW(enc.update(b, 1e-3, rng));
  b.next_observations.resize(kObs, 3);
  CHECK_THROWS_AS(enc.update(b, 1e-3, rng), bcpo::Error);
}

TEST_CASE("kl: save and load round trip exactly", "[kl]") {
  KlEncoder a = make_kl(args_for(kObs, kAct, 1));
  Rng data(2), rng(3);
  for (int i = 0; i < 3; ++i)
    a.update(synthetic_batch(32, data), 0.1, rng);
  std::stringstream saved;
  a.save(saved);
  KlEncoder b = make_kl(args_for(kObs, kAct, 99));
  const EncoderBatch test = synthetic_batch(20, data);
  REQUIRE(encode_mean(a, test.windows) != encode_mean(b, test.windows));
  b.load(saved);
  CHECK(b.update_count() == 3);
  CHECK(encode_mean(a, test.windows) == encode_mean(b, test.windows));
  // The next update is the same too (decoder and Adam state restored).
  const EncoderBatch next = synthetic_batch(32, data);
  Rng ua(7), ub(7);
  const auto ma = a.update(next, 0.1, ua);
  const std::vector<bcpo::Metric> copy(ma.metrics.begin(), ma.metrics.end());
  const auto mb = b.update(next, 0.1, ub);
  for (std::size_t i = 0; i < copy.size(); ++i)
    CHECK(mb.metrics[i].value == copy[i].value);
  CHECK(encode_mean(a, test.windows) == encode_mean(b, test.windows));
}

TEST_CASE("kl: wrong shapes, a mismatched or damaged state are refused", "[kl]") {
  KlEncoder enc = make_kl(args_for());
  Rng data(2), rng(3);
  enc.update(synthetic_batch(16, data), 0.1, rng);
  const EncoderBatch test = synthetic_batch(8, data);
  const Eigen::MatrixXf before = encode_mean(enc, test.windows);

  // Batches.
  const auto bad_update = [&](const std::function<void(EncoderBatch&)>& damage) {
    EncoderBatch b = synthetic_batch(16, data);
    damage(b);
    CHECK_THROWS_AS(enc.update(b, 0.1, rng), bcpo::Error);
    CHECK(enc.update_count() == 1);
  };
  bad_update([](EncoderBatch& b) { b.windows.steps.conservativeResize(49, Eigen::NoChange); });
  bad_update([](EncoderBatch& b) { b.windows.mask.conservativeResize(9, Eigen::NoChange); });
  bad_update([](EncoderBatch& b) { b.weights.resize(3); });
  bad_update([](EncoderBatch& b) { b.context_bins.resize(3); });
  bad_update([](EncoderBatch& b) { b.context_bins[2] = kBins; });
  bad_update([](EncoderBatch& b) { b.contexts.resize(2, 16); });
  bad_update([](EncoderBatch& b) { b.windows = WindowBatch{}; });
  CHECK_THROWS_AS(enc.update(synthetic_batch(8, data), std::nan(""), rng), bcpo::Error);
  Eigen::MatrixXf mean, log_std;
  WindowBatch wrong = test.windows;
  wrong.mask.conservativeResize(Eigen::NoChange, 7);
  CHECK_THROWS_AS(enc.encode(wrong, test.contexts, mean, log_std), bcpo::Error);

  // States.
  KlEncoder donor = make_kl(args_for(kObs, kAct, 5));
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
  for (const std::string& other :
       {std::string("latent_dim: 3\n"), std::string("window: 5\n"), std::string("hidden: [64]\n"),
        std::string("decoder_target: next_state\n"), std::string("decoder_hidden: [32]\n")}) {
    std::string yaml = "lr: 1e-3\n" + other;
    if (other.rfind("hidden", 0) != 0)
      yaml += "hidden: [128, 128]\n";
    if (other.rfind("decoder_hidden", 0) != 0)
      yaml += "decoder_hidden: [64, 64]\n";
    KlEncoder o = make_kl(args_for(), yaml);
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  {
    KlEncoder o = make_kl(args_for(3, kAct));
    std::stringstream out;
    o.save(out);
    rejected(out.str());
  }
  rejected(bytes.substr(0, bytes.size() / 2));
  rejected(bytes.substr(0, bytes.size() - 1));
  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x40);
  rejected(flipped);
  rejected("");
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "kl.updates"; }));
  rejected(rewrite_without(bytes, [](const std::string& n) { return n == "kl.adam.steps"; }));
  rejected(rewrite_without(
      bytes, [](const std::string& n) { return n.rfind("kl.adam.v.decoder", 0) == 0; }));
  rejected(
      rewrite_without(bytes, [](const std::string& n) { return n.rfind("decoder.", 0) == 0; }));
  std::istringstream in(bytes);
  enc.load(in);
  CHECK(enc.update_count() == 2);
  CHECK(encode_mean(enc, test.windows) == encode_mean(donor, test.windows));
}

TEST_CASE("kl: a non-finite loss is an error naming the loss and the update", "[kl]") {
  KlEncoder enc = make_kl(args_for());
  Rng data(2), rng(3);
  enc.update(synthetic_batch(16, data), 0.1, rng);
  enc.update(synthetic_batch(16, data), 0.1, rng);
  const EncoderBatch test = synthetic_batch(8, data);
  const Eigen::MatrixXf before = encode_mean(enc, test.windows);
  EncoderBatch b = synthetic_batch(16, data);
  b.contexts(0, 4) = std::numeric_limits<float>::quiet_NaN();
  const auto msg = message_of<bcpo::Error>([&] { enc.update(b, 0.1, rng); });
  CHECK_THAT(msg, Catch::Contains("NLL") && Catch::Contains("update 2") && Catch::Contains("kl"));
  CHECK(enc.update_count() == 2);
  CHECK(encode_mean(enc, test.windows) == before);
  EncoderBatch w = synthetic_batch(16, data);
  w.windows.steps(3, 2) = std::numeric_limits<float>::infinity();
  CHECK_THROWS_AS(enc.update(w, 0.1, rng), bcpo::Error);
  CHECK(encode_mean(enc, test.windows) == before);
}

TEST_CASE("kl: the SDK's round-trip check finds no difference", "[kl]") {
  KlEncoder used = make_kl(args_for(kObs, kAct, 1));
  Rng data(2), rng(3);
  for (int i = 0; i < 3; ++i)
    used.update(synthetic_batch(32, data), 0.1, rng);
  KlEncoder fresh = make_kl(args_for(kObs, kAct, 99));
  const auto problems =
      bcpo::testing::encoder_round_trip_problems(used, fresh, synthetic_batch(32, data), 0.1);
  for (const auto& p : problems)
    UNSCOPED_INFO(p);
  CHECK(problems.empty());
}

TEST_CASE(
    "kl: the window standardizer: mean 0 and std 1 per position and feature, masks kept and "
    "not counted, batches folded in as one",
    "[kl]") {
  using bcpo::kl::WindowStandardizer;
  const Eigen::Index step = 3, k = 4, n = 50;
  Rng data(4);
  // Each position has its own level (as a probe's shared path gives): 100, 120, 140, 160.
  const auto batch = [&](Eigen::Index cols) {
    WindowBatch w;
    w.steps.resize(k * step, cols);
    w.mask.setOnes(k, cols);
    for (Eigen::Index b = 0; b < cols; ++b) {
      for (Eigen::Index t = 0; t < k; ++t) {
        w.steps(t * step + 0, b) = static_cast<float>(100 + 20 * t + 5 * data.normal());
        w.steps(t * step + 1, b) = static_cast<float>(0.01 * data.normal());  // small
        w.steps(t * step + 2, b) = 0.5f;                                      // constant
      }
      if (b % 5 == 0)
        w.mask(k - 1, b) = 0;  // a partial window: its last step is missing
    }
    for (Eigen::Index b = 0; b < cols; b += 5)
      w.steps.col(b).tail(step).setZero();
    return w;
  };
  const WindowBatch first = batch(n), second = batch(n);
  WindowStandardizer once(step, k), twice(step, k);
  WindowBatch both;
  both.steps.resize(k * step, 2 * n);
  both.steps << first.steps, second.steps;
  both.mask.resize(k, 2 * n);
  both.mask << first.mask, second.mask;
  once.observe(both);
  twice.observe(first);
  twice.observe(second);
  for (Eigen::Index t = 0; t < k; ++t) {
    CHECK(once.count(t) == twice.count(t));
    CHECK(once.count(t) == (t == k - 1 ? 2 * n - 2 * n / 5 : 2 * n));  // missing steps uncounted
  }
  WindowBatch a, b;
  once.apply(both, a);
  twice.apply(both, b);
  CHECK((a.steps - b.steps).cwiseAbs().maxCoeff() < 1e-5f);
  for (Eigen::Index col = 0; col < 2 * n; ++col) {
    for (Eigen::Index t = 0; t < k; ++t) {
      if (a.mask(t, col) == 0)
        CHECK(a.steps.col(col).segment(t * step, step).isZero());  // missing steps stay 0
    }
  }
  // At every position, over its valid steps: mean 0 and variance 1 (the small feature's shrunk
  // by the floor), the constant one 0. Statistics pooled over positions would leave the first
  // feature's levels (variance 500 beside 25) in place.
  const auto moments = [&](const WindowBatch& w, Eigen::Index t, Eigen::Index f) {
    double sum = 0, sum2 = 0, count = 0;
    for (Eigen::Index col = 0; col < w.steps.cols(); ++col) {
      if (w.mask(t, col) == 0)
        continue;
      const double v = w.steps(t * step + f, col);
      sum += v, sum2 += v * v, ++count;
    }
    const double mean = sum / count;
    return std::pair{mean, sum2 / count - mean * mean};
  };
  for (Eigen::Index t = 0; t < k; ++t) {
    const double small = moments(both, t, 1).second;
    for (Eigen::Index f = 0; f < step; ++f) {
      const auto [mean, var] = moments(a, t, f);
      INFO("position " << t << ", feature " << f);
      CHECK(std::abs(mean) < 1e-3);
      CHECK(var == Approx(f == 2 ? 0.0 : f == 1 ? small / (small + 1e-4) : 1.0).margin(1e-3));
    }
  }
  // A position never observed is read with mean 0 and std 1, clipped: before any observation
  // apply() clips; after windows without a last step, that step is clipped and nothing else.
  const auto clipped = [](const Eigen::MatrixXf& m) {
    return Eigen::MatrixXf(
        m.cwiseMax(-WindowStandardizer::kClip).cwiseMin(WindowStandardizer::kClip));
  };
  WindowStandardizer fresh(step, k);
  WindowBatch copy;
  fresh.apply(first, copy);
  CHECK(copy.steps == clipped(first.steps));
  WindowBatch short_windows = first;
  short_windows.mask.row(k - 1).setZero();
  short_windows.steps.bottomRows(step).setZero();
  WindowStandardizer partial(step, k);
  partial.observe(short_windows);
  CHECK(partial.count(k - 1) == 0);
  partial.apply(first, copy);
  CHECK(copy.steps.bottomRows(step) == clipped(first.steps.bottomRows(step)));
  CHECK(std::abs(copy.steps.topRows(step).row(0).mean()) < 0.5f);  // observed: standardized
}

TEST_CASE("kl: window_next_state: delta gives s' - s in every step, masked steps stay 0", "[kl]") {
  Rng data(5);
  EncoderBatch b = synthetic_batch(40, data);
  WindowBatch d;
  bcpo::kl::next_state_deltas(b.windows, d, kObs, kAct);
  const Eigen::Index step = 2 * kObs + kAct;
  CHECK(d.mask == b.windows.mask);
  for (Eigen::Index col = 0; col < b.size(); ++col) {
    for (Eigen::Index t = 0; t < kWindow; ++t) {
      const auto in = b.windows.steps.col(col).segment(t * step, step);
      const auto out = d.steps.col(col).segment(t * step, step);
      CHECK(out.head(kObs + kAct) == in.head(kObs + kAct));
      CHECK(out.tail(kObs) == in.tail(kObs) - in.head(kObs));
      if (b.windows.mask(t, col) == 0)
        CHECK(out.isZero());
    }
  }
}

namespace {

// Trains `enc` for 1500 updates on synthetic batches whose states s and s' (every valid step of a
// window) are moved by `window_offset()` (kObs values, drawn per window), and scores its means on
// 512 new windows moved the same way.
bcpo::nn::CentroidEstimate held_out_after_learning(
    KlEncoder& enc, Rng& data, Rng& rng, const std::function<Eigen::VectorXf()>& window_offset) {
  const auto moved = [&](EncoderBatch b) {
    const Eigen::Index step = 2 * kObs + kAct;
    for (Eigen::Index col = 0; col < b.windows.steps.cols(); ++col) {
      const Eigen::VectorXf offset = window_offset();
      for (Eigen::Index t = 0; t < b.windows.mask.rows(); ++t) {
        if (b.windows.mask(t, col) == 0)
          continue;
        b.windows.steps.col(col).segment(t * step, kObs) += offset;
        b.windows.steps.col(col).segment(t * step + kObs + kAct, kObs) += offset;
      }
    }
    return b;
  };
  for (int i = 0; i < 1500; ++i)
    enc.update(moved(synthetic_batch(128, data)), 1e-3, rng);
  const EncoderBatch test = moved(synthetic_batch(512, data));
  bcpo::nn::CentroidMiEstimator estimator;
  return estimator(encode_mean(enc, test.windows), test.context_bins, kBins);
}

}  // namespace

TEST_CASE("kl: normalize_windows learns a context a large common offset hides", "[kl]") {
  // The synthetic windows with every observation feature moved by 1000: the context's effect
  // is the same, small beside the values the network reads.
  KlEncoder enc = make_kl(args_for(kObs, kAct, 1), kLearn + "normalize_windows: true\n");
  Rng data(11), rng(12);
  const auto held = held_out_after_learning(
      enc, data, rng, [] { return Eigen::VectorXf(Eigen::VectorXf::Constant(kObs, 1000.0f)); });
  INFO("held-out mi " << held.mi << " acc " << held.accuracy);
  CHECK(held.accuracy > 0.8);
  CHECK(held.mi > 0.7 * std::log(4.0));
}

TEST_CASE(
    "kl: window_next_state: delta with normalize_windows learns a context each episode's own "
    "start hides",
    "[kl]") {
  // The synthetic windows with every episode moved by its own offset (std 20 per observation
  // feature) in s and s' alike: the absolute states say where the episode began, s' - s what the
  // gain did.
  KlEncoder enc = make_kl(args_for(kObs, kAct, 1),
                          kLearn + "normalize_windows: true\nwindow_next_state: delta\n");
  Rng data(13), rng(14);
  const auto held = held_out_after_learning(enc, data, rng, [&] {
    Eigen::VectorXf start(kObs);
    for (Eigen::Index i = 0; i < kObs; ++i)
      start[i] = static_cast<float>(20 * data.normal());
    return start;
  });
  INFO("held-out mi " << held.mi << " acc " << held.accuracy);
  CHECK(held.accuracy > 0.8);
  CHECK(held.mi > 0.7 * std::log(4.0));
}

TEST_CASE(
    "kl: a state saved with the other window_next_state, or with statistics pooled over the "
    "window's positions, is refused naming them",
    "[kl]") {
  KlEncoder delta = make_kl(args_for(kObs, kAct, 1), kSmall + "window_next_state: delta\n");
  KlEncoder absolute = make_kl(args_for(kObs, kAct, 1), kSmall);
  std::stringstream delta_state, absolute_state;
  delta.save(delta_state);
  absolute.save(absolute_state);
  CHECK_THROWS_WITH(absolute.load(delta_state),
                    Catch::Contains("window_next_state: saved as delta, configured as absolute"));
  CHECK_THROWS_WITH(delta.load(absolute_state),
                    Catch::Contains("window_next_state: saved as absolute, configured as delta"));

  // The first normalize_windows kept one statistic per feature for all k positions.
  const Eigen::Index step = 2 * kObs + kAct;
  bcpo::nn::ArchiveWriter w;
  w.add_number("kl.windows.count", 10);
  w.add("kl.windows.mean", Eigen::MatrixXd(Eigen::MatrixXd::Zero(step, 1)));
  w.add("kl.windows.m2", Eigen::MatrixXd(Eigen::MatrixXd::Ones(step, 1)));
  std::stringstream pooled;
  w.write(pooled);
  const auto r = bcpo::nn::ArchiveReader::read(pooled, "pooled state");
  const std::string problems = bcpo::kl::WindowStandardizer(step, kWindow).check(r, "kl.windows");
  CHECK_THAT(problems, Catch::Contains("pooled over the window's positions"));
}

TEST_CASE(
    "kl: normalize_windows: its statistics round trip, and a state of the other setting "
    "is refused naming it",
    "[kl]") {
  const std::string yaml = kSmall + "normalize_windows: true\n";
  KlEncoder a = make_kl(args_for(kObs, kAct, 1), yaml);
  Rng data(2), rng(3);
  for (int i = 0; i < 3; ++i)
    a.update(synthetic_batch(32, data), 0.1, rng);
  std::stringstream saved;
  a.save(saved);
  KlEncoder b = make_kl(args_for(kObs, kAct, 1), yaml);
  b.load(saved);
  const EncoderBatch test = synthetic_batch(20, data);
  CHECK(encode_mean(a, test.windows) == encode_mean(b, test.windows));
  saved.seekg(0);
  KlEncoder plain = make_kl(args_for(kObs, kAct, 1));
  CHECK_THROWS_WITH(plain.load(saved), Catch::Contains("normalize_windows"));
  std::stringstream plain_state;
  plain.save(plain_state);
  CHECK_THROWS_WITH(b.load(plain_state), Catch::Contains("normalize_windows"));
}
