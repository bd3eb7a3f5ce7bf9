// The trainer's parts on their own: the context bins of the sufficiency check, metrics.csv's
// writer, and the progress reporter. The loop they serve is tested end to end in test_train and
// test_resume.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "bcpo/context_bins.hpp"
#include "bcpo/encoder_schedule.hpp"
#include "bcpo/latent_cache.hpp"
#include "bcpo/metrics_log.hpp"
#include "bcpo/nn/window_encoder.hpp"
#include "bcpo/replay.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/sufficiency_estimate.hpp"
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

namespace {

// Eight Gaussian clusters in d dimensions: means at `separation` times random unit directions
// (fixed by the seed), unit variance (and a share `outliers` of each cluster's points drawn with
// 8 times the spread, for heavy tails).
struct Clusters {
  int dims;
  double separation;
  double outliers = 0;
  std::vector<Eigen::VectorXd> means;

  Clusters(int d, double sep, double outlier_share = 0) : dims(d), separation(sep) {
    outliers = outlier_share;
    bcpo::Rng rng(17);
    for (int j = 0; j < 8; ++j) {
      Eigen::VectorXd u(d);
      for (int i = 0; i < d; ++i)
        u[i] = rng.normal();
      means.push_back(separation * u.normalized());
    }
  }
  void sample(int per_bin, bcpo::Rng& rng, Eigen::MatrixXf& z, Eigen::VectorXi& bins) const {
    z.resize(dims, 8 * per_bin);
    bins.resize(8 * per_bin);
    for (int j = 0; j < 8; ++j) {
      for (int k = 0; k < per_bin; ++k) {
        const int c = j * per_bin + k;
        const double spread = rng.uniform() < outliers ? 8.0 : 1.0;
        for (int i = 0; i < dims; ++i)
          z(i, c) =
              static_cast<float>(means[static_cast<std::size_t>(j)][i] + spread * rng.normal());
        bins[c] = j;
      }
    }
  }
  // log p(z | j) up to a constant shared by every j.
  double log_density(const Eigen::VectorXd& z, int j) const {
    const double d2 = (z - means[static_cast<std::size_t>(j)]).squaredNorm();
    const double inner = std::log(1 - outliers) - d2 / 2;
    if (outliers == 0)
      return inner;
    const double outer = std::log(outliers) - dims * std::log(8.0) - d2 / (2 * 64.0);
    const double top = std::max(inner, outer);
    return top + std::log(std::exp(inner - top) + std::exp(outer - top));
  }
  // I(C; Z) = log 8 + E[log p(c | z)], by Monte Carlo with the true densities.
  double true_mi() const {
    bcpo::Rng rng(99);
    Eigen::MatrixXf z;
    Eigen::VectorXi bins;
    sample(4000, rng, z, bins);
    double sum = 0;
    for (Eigen::Index b = 0; b < z.cols(); ++b) {
      const Eigen::VectorXd x = z.col(b).cast<double>();
      double top = -INFINITY;
      std::vector<double> l(8);
      for (int j = 0; j < 8; ++j)
        top = std::max(top, l[static_cast<std::size_t>(j)] = log_density(x, j));
      double s = 0;
      for (double v : l)
        s += std::exp(v - top);
      sum += l[static_cast<std::size_t>(bins[b])] - top - std::log(s);
    }
    return std::log(8.0) + sum / static_cast<double>(z.cols());
  }
};

bcpo::SufficiencyEstimate estimate(const Clusters& clusters, std::uint64_t seed) {
  bcpo::Rng rng(seed);
  Eigen::MatrixXf train, heldout;
  Eigen::VectorXi train_bins, heldout_bins;
  clusters.sample(128, rng, train, train_bins);
  clusters.sample(128, rng, heldout, heldout_bins);
  bcpo::HeldOutMiEstimator estimator;
  return estimator(train, train_bins, heldout, heldout_bins, 8);
}

}  // namespace

TEST_CASE(
    "the held-out bound on I(C, Z) is close to the truth on Gaussian clusters, latent 2 to 30") {
  const double entropy = std::log(8.0);
  for (int dims : {2, 8, 30}) {
    for (double separation : {0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0}) {
      const Clusters clusters(dims, separation);
      const double truth = clusters.true_mi();
      const bcpo::SufficiencyEstimate e = estimate(clusters, 5);
      INFO("latent " << dims << ", separation " << separation << ": truth " << truth
                     << " nats, estimate " << e.mi << " (tau " << e.temperature << ")");
      CHECK(e.mi <= e.entropy + 1e-12);
      CHECK(e.entropy <= entropy + 1e-12);
      if (truth > 0.2)
        CHECK(std::abs(e.mi - truth) <= std::max(0.05, 0.1 * truth));
      if (truth > 0.5)
        CHECK(e.mi > 0);
    }
  }
}

TEST_CASE("the held-out bound does not collapse where the in-sample centroid estimate reads 0") {
  // Humanoid's case (latent 30): the bins' centroids on a line, as an ordered context gives
  // them, and the spread within a bin in one direction only. The shared isotropic variance is
  // then 30 times too small along that direction, each window nearer a neighbouring centroid
  // costs tens of nats, and the in-sample estimate (CentroidMiEstimator, tau = 1) is clamped to
  // 0 while 88% of the windows are nearest their own centroid. The fitted tau tempers it.
  const int dims = 30;
  for (double separation : {1.0, 2.0, 3.0}) {
    bcpo::Rng rng(5);
    const auto sample = [&](Eigen::MatrixXf& z, Eigen::VectorXi& bins) {
      z.setZero(dims, 8 * 128);
      bins.resize(8 * 128);
      for (int b = 0; b < 8 * 128; ++b) {
        bins[b] = b / 128;
        z(0, b) = static_cast<float>(separation * bins[b] + rng.normal());
      }
    };
    Eigen::MatrixXf train, heldout;
    Eigen::VectorXi train_bins, heldout_bins;
    sample(train, train_bins);
    sample(heldout, heldout_bins);
    // The truth: only the first coordinate depends on the bin.
    bcpo::Rng mc(9);
    double sum = 0;
    const int n = 40000;
    for (int t = 0; t < n; ++t) {
      const auto j = static_cast<int>(mc.below(8));
      const double x = separation * j + mc.normal();
      std::vector<double> l(8);
      double top = -INFINITY;
      for (int c = 0; c < 8; ++c)
        top = std::max(top, l[static_cast<std::size_t>(c)] = -std::pow(x - separation * c, 2) / 2);
      double z = 0;
      for (double v : l)
        z += std::exp(v - top);
      sum += l[static_cast<std::size_t>(j)] - top - std::log(z);
    }
    const double truth = std::log(8.0) + sum / n;
    const bcpo::SufficiencyEstimate e =
        bcpo::HeldOutMiEstimator()(train, train_bins, heldout, heldout_bins, 8);
    bcpo::nn::CentroidMiEstimator in_sample;
    const bcpo::nn::CentroidEstimate old = in_sample(train, train_bins, 8);
    INFO("separation " << separation << ": truth " << truth << ", held-out " << e.mi << " (tau "
                       << e.temperature << "), in-sample " << old.mi << " (accuracy "
                       << old.accuracy << ")");
    CHECK(old.mi < 0.05);  // the collapse this estimator exists for
    CHECK(std::abs(e.mi - truth) <= std::max(0.05, 0.1 * truth));
    CHECK(e.temperature < 0.2);
  }
}

TEST_CASE("the held-out bound: no information gives about 0, never below 0 or above H") {
  const Clusters clusters(8, 0.0);
  const bcpo::SufficiencyEstimate e = estimate(clusters, 3);
  CHECK(e.mi >= 0);
  CHECK(e.mi < 0.05);
  // Empty inputs and a held-out bin without training windows.
  bcpo::HeldOutMiEstimator estimator;
  Eigen::MatrixXf none(4, 0);
  Eigen::VectorXi no_bins(0);
  CHECK(estimator(none, no_bins, none, no_bins, 8).mi == 0);
  Eigen::MatrixXf train = Eigen::MatrixXf::Zero(2, 2), heldout = Eigen::MatrixXf::Zero(2, 2);
  train(0, 1) = 5;
  heldout(0, 1) = 5;
  Eigen::VectorXi train_bins(2), heldout_bins(2);
  train_bins << 0, 1;
  heldout_bins << 0, 3;  // bin 3 has no class: left out
  const bcpo::SufficiencyEstimate one = estimator(train, train_bins, heldout, heldout_bins, 4);
  CHECK(one.entropy == 0);
  CHECK(one.mi == 0);
  CHECK(one.accuracy == 1);
}

namespace {

// An encoder that records which episodes its update batches come from (each episode's
// observations carry its id) and encodes a window as its context value (so the held-out
// estimate has something to find).
class SpyEncoder final : public bcpo::Encoder {
 public:
  int latent_dim() const override { return 1; }
  int window_length() const override { return 2; }
  bool trainable() const override { return true; }
  void encode(const bcpo::WindowBatch& windows, const Eigen::MatrixXf&, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override {
    mean = windows.steps.row(1);  // s_0[1], the context value
    log_std = Eigen::MatrixXf::Zero(1, windows.size());
  }
  bcpo::EncoderUpdate update(const bcpo::EncoderBatch& batch, double, bcpo::Rng&) override {
    for (Eigen::Index b = 0; b < batch.windows.size(); ++b)
      trained_on.push_back(static_cast<std::int64_t>(batch.windows.steps(0, b)));
    return bcpo::EncoderUpdate{0.0, 0.0, 0.5, {}};
  }
  void save(std::ostream&) const override {}
  void load(std::istream&) override {}
  std::vector<std::int64_t> trained_on;
};

class FlatSampler final : public bcpo::ContextSampler {
 public:
  bcpo::Context sample(bcpo::Rng& rng) override { return bcpo::Context{{rng.uniform(0.75, 2.0)}}; }
  void observe(const bcpo::Context&, double) override {}
  double probability(const bcpo::Context&) const override { return 0.8; }
  void save(std::ostream&) const override {}
  void load(std::istream&) override {}
};

}  // namespace

TEST_CASE("held-out episodes never enter an encoder batch, and their estimate is logged") {
  bcpo::TrainOptions options;
  options.encoder_batch_size = 64;
  options.recent_episodes = 40;
  options.encoder_pretrain_steps = 10;
  options.encoder_updates = 5;
  options.mi_heldout_every = 4;
  const bcpo::ContextSpace space({real_feature("kappa", 0.75, 2.0)});
  FlatSampler sampler;
  bcpo::ReplayBuffer buffer(2, 1, 100000);
  auto spy = std::make_shared<SpyEncoder>();
  bcpo::EncoderSchedule::Setup setup;
  setup.observation_dim = 2;
  setup.action_dim = 1;
  setup.seed = 3;
  setup.encoder_name = "spy";
  bcpo::EncoderSchedule schedule(options, spy, space, sampler, buffer, setup);
  bcpo::Rng rng(1);
  const auto add_episode = [&] {
    const bcpo::Context c = sampler.sample(rng);
    const std::int64_t id = buffer.begin_episode(c, 0.8);
    const std::vector<float> obs{static_cast<float>(id), static_cast<float>(c.values[0])};
    const std::vector<float> action{0.0f};
    for (int t = 0; t < 5; ++t)
      buffer.add(obs, action, 0.0, obs, false);
    buffer.end_episode();
  };
  for (int e = 0; e < 30; ++e)
    add_episode();
  schedule.start_learning(0);
  for (int e = 0; e < 50; ++e) {
    add_episode();
    schedule.after_episode(5, 1000 + e);
  }
  REQUIRE_FALSE(spy->trained_on.empty());
  std::size_t held = 0, seen = 0;
  for (std::int64_t id = 0; id < 80; ++id)
    held += schedule.held_out(id) ? 1 : 0;
  CHECK(held == 20);  // exactly one in four
  for (std::int64_t id : spy->trained_on)
    seen += schedule.held_out(id) ? 1 : 0;
  CHECK(seen == 0);
  CHECK(spy->trained_on.size() == (10 + 50 * 5) * 64u);
  // z is the context itself here: the held-out windows identify their bins.
  CHECK(schedule.mi_heldout() > 1.5);
  CHECK(schedule.mi_heldout() <= std::log(8.0) + 1e-9);
  const std::vector<std::string> columns = schedule.column_names();
  CHECK(std::find(columns.begin(), columns.end(), "mi_heldout") != columns.end());
}

namespace {

// Records the step index (each observation's first value) that begins every window it is
// given, for updates and for encodings, and the first step of each positive window.
class WindowStartSpy final : public bcpo::Encoder {
 public:
  int latent_dim() const override { return 1; }
  int window_length() const override { return 3; }
  bool trainable() const override { return true; }
  bool needs_positives() const override { return true; }
  void encode(const bcpo::WindowBatch& windows, const Eigen::MatrixXf&, Eigen::MatrixXf& mean,
              Eigen::MatrixXf& log_std) override {
    record(windows, encoded_from);
    mean = Eigen::MatrixXf::Zero(1, windows.size());
    log_std = Eigen::MatrixXf::Zero(1, windows.size());
  }
  bcpo::EncoderUpdate update(const bcpo::EncoderBatch& batch, double, bcpo::Rng&) override {
    record(batch.windows, trained_from);
    record(batch.positives, positives_from);
    return bcpo::EncoderUpdate{0.0, 0.0, 0.5, {}};
  }
  void save(std::ostream&) const override {}
  void load(std::istream&) override {}
  std::vector<int> trained_from, encoded_from, positives_from;

 private:
  static void record(const bcpo::WindowBatch& windows, std::vector<int>& into) {
    for (Eigen::Index b = 0; b < windows.size(); ++b) {
      if (windows.mask(0, b) > 0)
        into.push_back(static_cast<int>(windows.steps(0, b)));
    }
  }
};

// Twelve-step episodes whose observations carry their step index (s[0] = t) and context, and
// an encoder schedule over them whose encoder records where its windows start.
struct StepIndexedRun {
  bcpo::ContextSpace space{std::vector<bcpo::ContextFeature>{real_feature("kappa", 0.75, 2.0)}};
  FlatSampler sampler;
  bcpo::ReplayBuffer buffer{2, 1, 100000};
  std::shared_ptr<WindowStartSpy> spy = std::make_shared<WindowStartSpy>();
  bcpo::EncoderSchedule schedule;
  bcpo::Rng rng;

  // `options` must outlive the run (the schedule reads it).
  StepIndexedRun(const bcpo::TrainOptions& options, int window_start, std::uint64_t seed)
      : schedule(options, spy, space, sampler, buffer, setup(window_start, seed)), rng(seed + 1) {}

  static bcpo::EncoderSchedule::Setup setup(int window_start, std::uint64_t seed) {
    bcpo::EncoderSchedule::Setup s;
    s.observation_dim = 2;
    s.action_dim = 1;
    s.seed = seed;
    s.encoder_name = "spy";
    s.window_start = window_start;
    return s;
  }
  void add_episode() {
    const bcpo::Context c = sampler.sample(rng);
    buffer.begin_episode(c, 0.8);
    const std::vector<float> action{0.0f};
    for (int t = 0; t < 12; ++t) {
      const std::vector<float> obs{static_cast<float>(t), static_cast<float>(c.values[0])};
      buffer.add(obs, action, 0.0, obs, false);
    }
    buffer.end_episode();
  }
  // `warmup` episodes, then `learning` ones each followed by the schedule's inner loop.
  void train(int warmup, int learning) {
    for (int e = 0; e < warmup; ++e)
      add_episode();
    schedule.start_learning(0);
    for (int e = 0; e < learning; ++e) {
      add_episode();
      schedule.after_episode(12, 1000 + e);
    }
  }
};

}  // namespace

TEST_CASE("encoder.window_start: every window the schedule builds starts that many steps in") {
  bcpo::TrainOptions options;
  options.encoder_batch_size = 32;
  options.recent_episodes = 20;
  options.encoder_pretrain_steps = 4;
  options.encoder_updates = 3;
  options.partial_windows = 0.5;  // partial windows start there too
  options.mi_heldout_every = 3;   // and the held-out estimate's
  StepIndexedRun run(options, 4, 5);
  run.train(20, 10);
  const auto& spy = run.spy;
  REQUIRE_FALSE(spy->trained_from.empty());
  REQUIRE_FALSE(spy->encoded_from.empty());  // the held-out estimate's encodings
  REQUIRE_FALSE(spy->positives_from.empty());
  const auto all_equal = [](const std::vector<int>& v, int value) {
    return std::all_of(v.begin(), v.end(), [&](int x) { return x == value; });
  };
  CHECK(all_equal(spy->trained_from, 4));
  CHECK(all_equal(spy->encoded_from, 4));
  // Positives of a 12-step episode: a later window of the same one, from step 4 + 3 = 7 on.
  CHECK(std::all_of(spy->positives_from.begin(), spy->positives_from.end(),
                    [](int first) { return first >= 7 && first <= 9; }));

  // The agent's z: the latent cache encodes the same window.
  spy->encoded_from.clear();
  bcpo::LatentCache cache(2, 1, 1);
  for (std::size_t i = 0; i < run.buffer.episode_count(); ++i)
    cache.add_episode(run.buffer.episode_id(i));
  bcpo::ReplaySample sample;
  bcpo::Rng replay_rng(3), latent_rng(4);
  run.buffer.sample(16, replay_rng, sample);
  Eigen::MatrixXf latents;
  cache.fill(sample, run.buffer, *spy, 3, 4, 1, run.space, false, latent_rng, latents);
  REQUIRE_FALSE(spy->encoded_from.empty());
  CHECK(all_equal(spy->encoded_from, 4));
}

TEST_CASE("encoder update blocks: per-steps updates wait for a whole N_enc, none are lost") {
  const auto updates_by_episode = [](bool blocks) {
    bcpo::TrainOptions options;
    options.encoder_batch_size = 8;
    options.recent_episodes = 10;
    options.encoder_pretrain_steps = 0;
    options.encoder_updates = 10;
    options.encoder_updates_per_steps = 100;  // 10 updates per 100 steps
    options.encoder_update_blocks = blocks;
    const bcpo::ContextSpace space({real_feature("kappa", 0.75, 2.0)});
    FlatSampler sampler;
    bcpo::ReplayBuffer buffer(2, 1, 100000);
    auto spy = std::make_shared<SpyEncoder>();
    bcpo::EncoderSchedule::Setup setup;
    setup.observation_dim = 2;
    setup.action_dim = 1;
    setup.encoder_name = "spy";
    bcpo::EncoderSchedule schedule(options, spy, space, sampler, buffer, setup);
    bcpo::Rng rng(6);
    std::vector<std::int64_t> counts;
    schedule.start_learning(0);
    for (int e = 0; e < 8; ++e) {
      const bcpo::Context c = sampler.sample(rng);
      buffer.begin_episode(c, 0.8);
      const std::vector<float> obs{0.0f, static_cast<float>(c.values[0])}, action{0.0f};
      for (int t = 0; t < 30; ++t)
        buffer.add(obs, action, 0.0, obs, false);
      buffer.end_episode();
      const std::int64_t before = schedule.updates();
      schedule.after_episode(30, 30 * (e + 1));
      counts.push_back(schedule.updates() - before);
    }
    return counts;
  };
  // 30-step episodes: 3 updates each, or 12 after every fourth episode (its 120 steps).
  CHECK(updates_by_episode(false) == std::vector<std::int64_t>{3, 3, 3, 3, 3, 3, 3, 3});
  CHECK(updates_by_episode(true) == std::vector<std::int64_t>{0, 0, 0, 12, 0, 0, 0, 12});
}

TEST_CASE(
    "train.encoder_window_shift: training windows start 0..n steps after O_k, O_k elsewhere") {
  bcpo::TrainOptions options;
  options.encoder_batch_size = 64;
  options.recent_episodes = 20;
  options.encoder_pretrain_steps = 4;
  options.encoder_updates = 3;
  options.encoder_window_shift = 2;
  options.mi_heldout_every = 3;
  StepIndexedRun run(options, 1, 8);
  run.train(20, 5);
  const auto& spy = run.spy;
  const std::set<int> starts(spy->trained_from.begin(), spy->trained_from.end());
  CHECK(starts == std::set<int>{1, 2, 3});  // every shift 0..2 from step 1, and no other
  // The held-out estimate reads O_k itself.
  const std::set<int> estimated(spy->encoded_from.begin(), spy->encoded_from.end());
  CHECK(estimated == std::set<int>{1});
  // A positive follows its own window: from its start + k on.
  CHECK(std::all_of(spy->positives_from.begin(), spy->positives_from.end(),
                    [](int first) { return first >= 4 && first <= 9; }));
}
