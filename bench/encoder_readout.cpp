// Does an encoder config's z carry the context to windows it never trained on? Trains an encoder
// plugin on the first N windows of a file (examples/python/probe_windows.py writes them) the way
// the trainer does (a batch of 256 drawn from the newest `--recent` windows, `--updates` updates
// after each new window, a share of partial windows), then fits a ridge read-out of the context
// from z's means on other training-range windows and scores it on the file's test windows. A few
// minutes instead of a training run; the run's own check is `bcpo embed RUN --grid ood`.
//
//   bcpo_encoder_readout WINDOWS --encoder "{name: kl, latent_dim: 8, normalize_windows: true}"
//       [--train-windows 250] [--updates 50] [--recent 100] [--beta 0.01] [--partial 0.25]
//       [--train-range 0.75 2.0] [--seed 0]
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "bcpo/config.hpp"
#include "bcpo/context.hpp"
#include "bcpo/context_bins.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/error.hpp"
#include "bcpo/registry.hpp"
#include "bcpo/rng.hpp"

namespace {

struct Windows {
  std::int64_t train = 0, obs_dim = 0, act_dim = 0, k = 0;
  Eigen::MatrixXf steps;   // one window per column
  Eigen::VectorXf values;  // the context feature of each
};

Windows read_windows(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw bcpo::Error(path + ": cannot open");
  std::int64_t header[6];
  in.read(reinterpret_cast<char*>(header), sizeof header);
  const auto [rows, cols, train, obs, act, k] =
      std::tuple{header[0], header[1], header[2], header[3], header[4], header[5]};
  if (!in || rows < 1 || train < 1 || train > rows || obs < 1 || act < 0 || k < 1 ||
      cols != k * (2 * obs + act)) {
    throw bcpo::Error(path + ": not a window file of examples/python/probe_windows.py (header " +
                      std::to_string(rows) + " rows, " + std::to_string(cols) + " columns)");
  }
  Windows w{train, obs, act, k, Eigen::MatrixXf(cols, rows), Eigen::VectorXf(rows)};
  in.read(reinterpret_cast<char*>(w.steps.data()), static_cast<std::streamsize>(4 * rows * cols));
  in.read(reinterpret_cast<char*>(w.values.data()), static_cast<std::streamsize>(4 * rows));
  if (!in)
    throw bcpo::Error(path + ": shorter than its header says");
  return w;
}

// R^2 on (z_test, y_test) of a ridge regression (1e-3, standardized z) fit on (z_fit, y_fit).
double readout_r2(const Eigen::MatrixXf& z_fit, const Eigen::VectorXf& y_fit,
                  const Eigen::MatrixXf& z_test, const Eigen::VectorXf& y_test) {
  const Eigen::MatrixXd fit = z_fit.cast<double>(), test = z_test.cast<double>();
  const Eigen::VectorXd mean = fit.rowwise().mean();
  const Eigen::MatrixXd centred = fit.colwise() - mean;
  const Eigen::ArrayXd scale = centred.array().square().rowwise().mean().sqrt() + 1e-8;
  const Eigen::MatrixXd a = centred.array().colwise() / scale;
  const Eigen::MatrixXd b = (test.colwise() - mean).array().colwise() / scale;
  const double y_mean = y_fit.cast<double>().mean();
  const Eigen::VectorXd target = y_fit.cast<double>().array() - y_mean;
  const Eigen::MatrixXd gram =
      a * a.transpose() + 1e-3 * Eigen::MatrixXd::Identity(a.rows(), a.rows());
  const Eigen::VectorXd w = gram.ldlt().solve(a * target);
  const Eigen::VectorXd predicted = (b.transpose() * w).array() + y_mean;
  const Eigen::VectorXd truth = y_test.cast<double>();
  return 1 - (predicted - truth).squaredNorm() / (truth.array() - truth.mean()).square().sum();
}

int run(int argc, char** argv) {
  if (argc < 2)
    throw bcpo::Error(
        "usage: bcpo_encoder_readout WINDOWS --encoder YAML [options]; see the "
        "header of bench/encoder_readout.cpp");
  const std::string path = argv[1];
  std::string encoder_yaml;
  int train_windows = 250, updates = 50, recent = 100;
  double beta = 0.01, partial = 0.25, low = 0.75, high = 2.0;
  std::uint64_t seed = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string flag = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc)
        throw bcpo::Error(flag + " needs a value");
      return argv[++i];
    };
    // std::stoi and friends name only themselves in their errors.
    const auto number = [&](auto parse) {
      const std::string text = value();
      try {
        std::size_t used = 0;
        const auto v = parse(text, &used);
        if (used == text.size())
          return v;
      } catch (const std::exception&) {
      }
      throw bcpo::Error(flag + ": '" + text + "' is not a number");
    };
    const auto integer = [&] {
      return number([](const std::string& t, std::size_t* n) { return std::stoi(t, n); });
    };
    const auto real = [&] {
      return number([](const std::string& t, std::size_t* n) { return std::stod(t, n); });
    };
    if (flag == "--encoder")
      encoder_yaml = value();
    else if (flag == "--train-windows")
      train_windows = integer();
    else if (flag == "--updates")
      updates = integer();
    else if (flag == "--recent")
      recent = integer();
    else if (flag == "--beta")
      beta = real();
    else if (flag == "--partial")
      partial = real();
    else if (flag == "--seed") {
      const int value = integer();
      if (value < 0)
        throw bcpo::Error("--seed must be >= 0, got " + std::to_string(value));
      seed = static_cast<std::uint64_t>(value);
    } else if (flag == "--train-range")
      low = real(), high = real();
    else
      throw bcpo::Error("unknown option '" + flag + "'");
  }
  if (encoder_yaml.empty())
    throw bcpo::Error("--encoder is required (a YAML map, e.g. \"{name: kl, latent_dim: 8}\")");
  const Windows w = read_windows(path);
  const int k = static_cast<int>(w.k), obs = static_cast<int>(w.obs_dim),
            act = static_cast<int>(w.act_dim), step = 2 * obs + act;
  constexpr int kFitWindows = 500, kBatch = 256, kBins = 8;  // the trainer's train.mi_bins
  if (train_windows < 2 || train_windows + kFitWindows > w.train) {
    throw bcpo::Error(path + " has " + std::to_string(w.train) +
                      " training windows: --train-windows must leave " +
                      std::to_string(kFitWindows) + " for the read-out's fit");
  }
  if (!(high > low))
    throw bcpo::Error("--train-range: high must exceed low");
  if (updates < 1 || recent < 1 || !(beta >= 0) || !(partial >= 0 && partial <= 1))
    throw bcpo::Error("--updates and --recent must be >= 1, --beta >= 0, --partial in [0, 1]");

  bcpo::ContextFeature feature;
  feature.name = "context";
  feature.train = {low, high};
  feature.valid = feature.ood = feature.extreme = {std::min(0.0, low), std::max(10.0, high)};
  const bcpo::ContextSpace space({feature});
  const bcpo::ContextBins bins(space, kBins);  // the trainer's, as its batches carry them
  const bcpo::Registry registry(bcpo::Registry::default_search_path());
  bcpo::ConfigNode section = bcpo::parse_yaml(encoder_yaml, "--encoder");
  const bcpo::EncoderArgs args{obs, act, space, seed, 1};
  const auto encoder = registry.make_encoder(section, args);
  if (encoder->window_length() != k) {
    throw bcpo::Error("the encoder reads k = " + std::to_string(encoder->window_length()) +
                      " steps, the windows have " + std::to_string(k) + " (encoder.window)");
  }

  bcpo::Rng rng = bcpo::Rng::derive(seed, "encoder-readout");
  bcpo::EncoderBatch b;
  b.windows.steps.resize(k * step, kBatch);
  b.windows.mask.resize(k, kBatch);
  b.contexts.resize(1, kBatch);
  b.context_bins.resize(kBatch);
  b.num_bins = bins.count();
  b.weights = Eigen::VectorXf::Ones(kBatch);
  b.observations.resize(obs, kBatch);
  b.actions.resize(act, kBatch);
  b.next_observations.resize(obs, kBatch);
  bcpo::EncoderUpdate last;
  for (int seen = 1; seen <= train_windows; ++seen) {
    const int first = std::max(0, seen - recent);
    for (int u = 0; u < updates; ++u) {
      for (int j = 0; j < kBatch; ++j) {
        const int i = first + static_cast<int>(rng.below(static_cast<std::uint64_t>(seen - first)));
        int steps = k;
        if (k > 1 && rng.uniform() < partial)
          steps = 1 + static_cast<int>(rng.below(static_cast<std::uint64_t>(k - 1)));
        b.windows.steps.col(j) = w.steps.col(i);
        b.windows.steps.col(j).tail((k - steps) * step).setZero();
        b.windows.mask.col(j).setZero();
        b.windows.mask.col(j).head(steps).setOnes();
        const bcpo::Context context{{w.values[i]}};
        space.normalize_into(context, &b.contexts(0, j));
        b.context_bins[j] = bins.of(context);
        const int t = static_cast<int>(rng.below(static_cast<std::uint64_t>(steps)));
        b.observations.col(j) = w.steps.col(i).segment(t * step, obs);
        b.actions.col(j) = w.steps.col(i).segment(t * step + obs, act);
        b.next_observations.col(j) = w.steps.col(i).segment(t * step + obs + act, obs);
      }
      last = encoder->update(b, beta, rng);
    }
  }
  const auto means = [&](Eigen::Index first, Eigen::Index count) {
    bcpo::WindowBatch windows{w.steps.middleCols(first, count), Eigen::MatrixXf::Ones(k, count)};
    Eigen::MatrixXf mean, log_std;
    encoder->encode(windows, Eigen::MatrixXf(1, count), mean, log_std);
    return mean;
  };
  const Eigen::Index test_first = w.train, test_count = w.steps.cols() - w.train;
  const Eigen::MatrixXf trained = means(0, train_windows), fit = means(train_windows, kFitWindows),
                        test = means(test_first, test_count);
  const Eigen::VectorXf trained_y = w.values.head(train_windows),
                        fit_y = w.values.segment(train_windows, kFitWindows),
                        test_y = w.values.tail(test_count);
  std::printf("%s: %d training windows, %d updates after each (newest %d), beta %g\n", path.c_str(),
              train_windows, updates, recent, beta);
  std::printf("last update: loss %.3f, rate %.3f nats\n", last.loss, last.rate);
  std::printf(
      "read-out R^2 on the %ld test windows: %.3f (fit on %d new training-range windows), "
      "%.3f (fit on the training windows); on the training windows themselves %.3f\n",
      static_cast<long>(test_count), readout_r2(fit, fit_y, test, test_y), kFitWindows,
      readout_r2(trained, trained_y, test, test_y),
      readout_r2(trained, trained_y, trained, trained_y));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
