#include "bcpo/report.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <numeric>
#include <string_view>

#include "bcpo/config.hpp"
#include "bcpo/error.hpp"
#include "bcpo/io.hpp"
#include "bcpo/rng.hpp"

namespace bcpo {

namespace fs = std::filesystem;

double median_of(std::vector<double> v) {
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double interquartile_mean(std::vector<double> v) {
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t cut = v.size() / 4;
  const auto first = v.begin() + static_cast<std::ptrdiff_t>(cut);
  const auto last = v.end() - static_cast<std::ptrdiff_t>(cut);
  return std::accumulate(first, last, 0.0) / static_cast<double>(last - first);
}

double mean_of(const std::vector<double>& v) {
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double statistic(Statistic s, std::vector<double> values) {
  switch (s) {
    case Statistic::median:
      return median_of(std::move(values));
    case Statistic::iqm:
      return interquartile_mean(std::move(values));
    case Statistic::mean:
      return mean_of(values);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

Interval stratified_bootstrap(const std::vector<std::vector<double>>& strata, Statistic s,
                              int resamples, std::uint64_t seed, double confidence) {
  std::size_t total = 0;
  for (const auto& stratum : strata)
    total += stratum.size();
  if (total == 0 || resamples < 1) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  Rng rng = Rng::derive(seed, "report-bootstrap");
  std::vector<double> sample(total), stats(static_cast<std::size_t>(resamples));
  for (double& out : stats) {
    std::size_t k = 0;
    for (const auto& stratum : strata) {
      for (std::size_t i = 0; i < stratum.size(); ++i)
        sample[k++] = stratum[rng.below(stratum.size())];
    }
    out = statistic(s, sample);
  }
  std::sort(stats.begin(), stats.end());
  // Percentiles by the nearest rank below (no interpolation): a value some resample produced.
  const auto at = [&](double q) {
    const double pos = q * static_cast<double>(stats.size() - 1);
    return stats[static_cast<std::size_t>(
        std::clamp(std::floor(pos + 1e-9), 0.0, static_cast<double>(stats.size() - 1)))];
  };
  const double tail = (1.0 - confidence) / 2.0;
  return {at(tail), at(1.0 - tail)};
}

namespace {

std::optional<ConfigNode> read_json_file(const fs::path& file) {
  const std::optional<std::string> text = read_text_file(file);
  if (!text)
    return std::nullopt;
  try {
    return parse_yaml(*text, file.string());
  } catch (const std::exception& e) {
    throw Error(file.string() + ": unreadable: " + e.what());
  }
}

}  // namespace

std::optional<ConfigNode> read_run_summary(const fs::path& file) {
  if (const auto why = not_a_regular_file(file); why && *why != "missing")
    throw Error(file.string() + ": unreadable: " + *why);
  auto summary = read_json_file(file);
  // An empty one, or one that is not an object, cannot be told from a run without metrics.
  if (summary && !summary->is_map())
    throw Error(file.string() + ": unreadable: not a summary written by bcpo train (empty?)");
  return summary;
}

namespace {

// The step of the first periodic evaluation whose mean return reaches `threshold`.
std::optional<double> first_step_reaching(const ConfigNode& summary, double threshold) {
  const ConfigNode* evals = summary.find("evaluations");
  if (evals == nullptr || !evals->is_sequence())
    return std::nullopt;
  for (const auto& e : evals->items()) {
    const ConfigNode* step = e.find("step");
    const ConfigNode* ret = e.find("mean_return");
    if (step == nullptr || ret == nullptr)
      continue;
    const auto s = parse_number(*step), r = parse_number(*ret);
    if (s && r && *r >= threshold)
      return *s;
  }
  return std::nullopt;
}

constexpr std::string_view kStepsToReturn = "steps_to_return=";

}  // namespace

std::optional<double> steps_to_return_threshold(const std::string& metric) {
  if (metric.rfind(kStepsToReturn, 0) != 0)
    return std::nullopt;
  const std::string text = metric.substr(kStepsToReturn.size());
  const auto value = parse_number(ConfigNode::scalar(text, Location{"--metric", 0, 0}));
  if (!value || !std::isfinite(*value)) {
    throw Error("--metric " + metric +
                ": expected steps_to_return=R with R a return, e.g. steps_to_return=1500");
  }
  return *value;
}

std::map<std::string, double> read_run_metrics(const fs::path& run_dir,
                                               const std::vector<std::string>& requested) {
  std::map<std::string, double> out;
  const auto summary = read_run_summary(run_dir / "summary.json");
  if (!summary)
    return out;
  for (const auto& e : summary->entries()) {
    if (!e.value.is_scalar())
      continue;
    if (const auto v = parse_number(e.value); v && std::isfinite(*v))
      out[e.key] = *v;
  }
  // Steps to 80% of the final evaluation return (over the periodic evaluations).
  if (const auto final_return = out.find("final_eval_return"); final_return != out.end()) {
    if (const auto s = first_step_reaching(*summary, 0.8 * final_return->second))
      out["steps_to_80"] = *s;
  }
  // Steps to a fixed return; a run that never reached it counts at its budget (a lower bound).
  for (const std::string& metric : requested) {
    if (const auto threshold = steps_to_return_threshold(metric)) {
      if (const auto s = first_step_reaching(*summary, *threshold))
        out[metric] = *s;
      else if (const auto total = out.find("total_steps"); total != out.end())
        out[metric] = total->second;
    }
  }
  if (const auto evals = read_json_file(run_dir / "eval_summary.json"); evals && evals->is_map()) {
    for (const auto& backend : evals->entries()) {
      for (const auto& grid : backend.value.entries()) {
        for (const auto& m : grid.value.entries()) {
          const auto v = parse_number(m.value);
          if (!v || !std::isfinite(*v))
            continue;
          out[m.key + "@" + backend.key + "/" + grid.key] = *v;
          if (grid.key == "ood")
            out[m.key + "@" + backend.key] = *v;
        }
      }
    }
  }
  // What `bcpo embed` measured of z: embed_within_fraction, embed_probe_r2.<feature> and
  // embed_rank_correlation.<feature>.
  if (const auto embed = read_json_file(run_dir / "embedding_summary.json");
      embed && embed->is_map()) {
    if (const ConfigNode* w = embed->find("within_fraction"); w != nullptr && w->is_scalar()) {
      if (const auto v = parse_number(*w); v && std::isfinite(*v))
        out["embed_within_fraction"] = *v;
    }
    if (const ConfigNode* features = embed->find("features"); features && features->is_map()) {
      for (const auto& f : features->entries()) {
        if (!f.value.is_map())
          continue;
        for (const auto& [field, metric] :
             {std::pair{"probe_r2", "embed_probe_r2."},
              std::pair{"pc1_rank_correlation", "embed_rank_correlation."}}) {
          const ConfigNode* n = f.value.find(field);
          if (n == nullptr || !n->is_scalar())
            continue;
          if (const auto v = parse_number(*n); v && std::isfinite(*v))
            out[metric + f.key] = *v;
        }
      }
    }
  }
  return out;
}

}  // namespace bcpo
