#pragma once
// Statistics over runs for `bcpo report`: median, interquartile mean and mean, each with a
// stratified percentile-bootstrap confidence interval (runs resampled with replacement within
// each stratum, a stratum being one grid cell, so a group that pools cells keeps each cell's
// share of runs).
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bcpo/config.hpp"

namespace bcpo {

double median_of(std::vector<double> values);
// The mean of the middle half: sorted values with floor(n / 4) dropped at each end (as
// scipy.stats.trim_mean(x, 0.25), the IQM of Agarwal et al. 2021).
double interquartile_mean(std::vector<double> values);
double mean_of(const std::vector<double>& values);

struct Interval {
  double low = 0, high = 0;
};

enum class Statistic { median, iqm, mean };
double statistic(Statistic s, std::vector<double> values);

// The `confidence` percentile interval of `s` over `resamples` stratified bootstrap resamples
// drawn from `seed` (bcpo::Rng; the same inputs give the same interval).
Interval stratified_bootstrap(const std::vector<std::vector<double>>& strata, Statistic s,
                              int resamples = 2000, std::uint64_t seed = 0,
                              double confidence = 0.95);

// One run's numbers for a report, from its folder: summary.json (every numeric key, plus
// steps_to_80: the first evaluation step reaching 80% of the final evaluation return) and
// eval_summary.json (as <metric>@<backend>, grid "ood", and <metric>@<backend>/<grid>) and
// embedding_summary.json (embed_within_fraction, embed_probe_r2.<feature>,
// embed_rank_correlation.<feature>). Of `requested`, each steps_to_return=R: the first
// evaluation step whose mean return reaches R, or the run's total_steps where none did (the
// budget, a lower bound on the steps it needs).
std::map<std::string, double> read_run_metrics(const std::filesystem::path& run_dir,
                                               const std::vector<std::string>& requested = {});
// R of a metric named steps_to_return=R; nullopt for other names. Throws when R is not a number.
std::optional<double> steps_to_return_threshold(const std::string& metric);

// A run's summary.json as bcpo train wrote it (a map); nullopt when there is none. One that is
// a folder, a device, empty or not a map was damaged after the run (the trainer writes it whole,
// atomically): an Error naming the file and why.
std::optional<ConfigNode> read_run_summary(const std::filesystem::path& file);

}  // namespace bcpo
