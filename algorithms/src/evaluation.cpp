#include "bcpo/evaluation.hpp"
#include "bcpo/io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <string_view>

#include <fmt/format.h>

#include "bcpo/config.hpp"
#include "bcpo/contextual_policy.hpp"
#include "bcpo/error.hpp"
#include "bcpo/rng.hpp"
#include "bcpo/run_model.hpp"

namespace bcpo {

namespace {

constexpr int kNamedGridSteps = 8;  // 9 points per feature

// A tolerance for comparing grid values computed by floating-point steps with range bounds and
// defaults: relative to the magnitude of the numbers involved.
double tolerance(double a, double b) {
  return 1e-9 * std::max({1.0, std::abs(a), std::abs(b)});
}

bool contains_tolerant(const Range& r, double x) {
  return x >= r.low - tolerance(r.low, x) && x <= r.high + tolerance(r.high, x);
}

std::string format_value(double x) {
  return fmt::format("{:.6g}", x);
}

double parse_number(std::string_view text, const std::string& grid, const char* what) {
  // std::from_chars for double is not available everywhere: strtod on a copy, fully consumed.
  const std::string s(text);
  if (s.empty()) {
    throw Error(fmt::format("grid '{}': the {} is empty (expected A:B:STEP, e.g. 0.5:2.5:0.25)",
                            grid, what));
  }
  char* end = nullptr;
  const double x = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(x)) {
    throw Error(fmt::format(
        "grid '{}': the {} '{}' is not a finite number (expected A:B:STEP, e.g. 0.5:2.5:0.25)",
        grid, what, s));
  }
  return x;
}

// The scale factors A, A + STEP, ..., B of an "A:B:STEP" grid.
std::vector<double> parse_scale_grid(const std::string& grid) {
  const auto first = grid.find(':');
  const auto second = first == std::string::npos ? std::string::npos : grid.find(':', first + 1);
  if (first == std::string::npos || second == std::string::npos ||
      grid.find(':', second + 1) != std::string::npos) {
    throw Error(fmt::format(
        "grid '{}': unknown grid; expected 'in', 'ood', 'extreme' or A:B:STEP (scale factors of "
        "each feature's default, e.g. 0.5:2.5:0.25)",
        grid));
  }
  const std::string_view g(grid);
  const double a = parse_number(g.substr(0, first), grid, "start A");
  const double b = parse_number(g.substr(first + 1, second - first - 1), grid, "end B");
  const double step = parse_number(g.substr(second + 1), grid, "step STEP");
  if (step <= 0) {
    throw Error(fmt::format("grid '{}': the step must be > 0, got {}", grid, format_value(step)));
  }
  if (a > b) {
    throw Error(
        fmt::format("grid '{}': the start {} is greater than the end {} (A:B:STEP needs "
                    "A <= B)",
                    grid, format_value(a), format_value(b)));
  }
  const double count = std::floor((b - a) / step + 1e-9);
  constexpr double kMaxPoints = 10000;
  if (count + 1 > kMaxPoints) {
    throw Error(fmt::format("grid '{}': {} points per feature; at most {} are allowed", grid,
                            count + 1, kMaxPoints));
  }
  std::vector<double> scales;
  for (int i = 0; i <= static_cast<int>(count); ++i)
    scales.push_back(a + i * step);
  return scales;
}

}  // namespace

bool in_train_range(const ContextSpace& space, const Context& context) {
  for (std::size_t f = 0; f < space.size(); ++f) {
    if (!contains_tolerant(space[f].train, context.values[f]))
      return false;
  }
  return true;
}

std::vector<GridPoint> make_context_grid(const ContextSpace& space, const std::string& grid) {
  // Each feature's list of values.
  std::vector<std::vector<double>> values(space.size());
  const Range ContextFeature::*named = nullptr;
  if (grid == "in")
    named = &ContextFeature::train;
  else if (grid == "ood")
    named = &ContextFeature::ood;
  else if (grid == "extreme")
    named = &ContextFeature::extreme;

  if (named != nullptr) {
    for (std::size_t f = 0; f < space.size(); ++f) {
      const Range& r = space[f].*named;
      if (space[f].categorical()) {
        for (int i : space[f].categories_in(r))
          values[f].push_back(i);
        continue;
      }
      for (int i = 0; i <= kNamedGridSteps; ++i)
        values[f].push_back(i == kNamedGridSteps ? r.high
                                                 : r.low + r.width() * i / kNamedGridSteps);
    }
  } else {
    const std::vector<double> scales = parse_scale_grid(grid);
    for (std::size_t f = 0; f < space.size(); ++f) {
      // Scaling a category index means nothing: a categorical stays at its default.
      if (space[f].categorical()) {
        values[f].push_back(space[f].default_value);
        continue;
      }
      for (double s : scales)
        values[f].push_back(s * space[f].default_value);
    }
  }

  // Snap values that only differ from the default by rounding onto it (so the default context is
  // recognised and listed once), and refuse values outside a feature's valid range.
  for (std::size_t f = 0; f < space.size(); ++f) {
    const ContextFeature& feature = space[f];
    for (double& v : values[f]) {
      if (std::abs(v - feature.default_value) <= tolerance(v, feature.default_value))
        v = feature.default_value;
      if (!std::isfinite(v) || !feature.valid.contains(v)) {
        throw Error(fmt::format("grid '{}': {} = {} is outside its valid range [{}, {}]", grid,
                                feature.name, format_value(v), format_value(feature.valid.low),
                                format_value(feature.valid.high)));
      }
    }
  }

  std::vector<GridPoint> points;
  if (space.empty()) {
    // No context to vary: the one (empty) context.
    points.push_back({Context{}, true});
    return points;
  }
  const Context defaults = space.defaults();
  for (std::size_t f = 0; f < space.size(); ++f) {
    for (double v : values[f]) {
      Context c = defaults;
      c.values[f] = v;
      const bool seen = std::any_of(points.begin(), points.end(),
                                    [&](const GridPoint& p) { return p.context == c; });
      if (!seen)
        points.push_back({c, in_train_range(space, c)});
    }
  }
  if (points.empty())
    throw Error(fmt::format("grid '{}': the grid has no point", grid));
  return points;
}

double GridResult::mean() const {
  if (returns.empty())
    return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(returns.begin(), returns.end(), 0.0) / static_cast<double>(returns.size());
}

double GridResult::stddev() const {
  if (returns.empty())
    return std::numeric_limits<double>::quiet_NaN();
  const double m = mean();
  double sum = 0;
  for (double r : returns)
    sum += (r - m) * (r - m);
  return std::sqrt(sum / static_cast<double>(returns.size()));
}

PolicyEpisodes::PolicyEpisodes(Env& env, ContextualPolicy& policy, bool sampled)
    : env_(env),
      policy_(policy),
      sampled_(sampled),
      // A runaway guard: an env must end its episodes by its own time limit.
      step_limit_(env.info().max_steps > 0 ? static_cast<long long>(env.info().max_steps) + 1
                                           : 100'000'000LL),
      rng_(0),
      action_(static_cast<std::size_t>(env.info().action_space.dim())) {}

double PolicyEpisodes::run(const Context& context, std::uint64_t seed, bool until_window_full,
                           const EpisodeObserver& observer) {
  env_.set_context(context);
  env_.seed(seed);
  env_.reset(observation_);
  if (sampled_)
    rng_ = Rng::derive(seed, "sampled-actions");
  policy_.begin(context, /*sample=*/sampled_, rng_);
  double total = 0;
  if (observer && !observer(0, total, nullptr))
    return total;
  for (long long t = 0;; ++t) {
    if (until_window_full && policy_.window_full())
      break;
    if (t >= step_limit_) {
      throw Error(
          fmt::format("the {} env ran {} steps without ending an episode", env_.info().task, t));
    }
    const std::span<const float> obs(observation_.data(),
                                     static_cast<std::size_t>(observation_.size()));
    policy_.act(obs, /*deterministic=*/!sampled_, rng_, action_);
    env_.step(action_, result_);
    total += result_.reward;
    policy_.record(obs, action_,
                   std::span<const float>(result_.observation.data(),
                                          static_cast<std::size_t>(result_.observation.size())));
    if (observer && !observer(static_cast<int>(t + 1), total, &result_))
      break;
    if (result_.done())
      break;
    observation_ = result_.observation;
  }
  return total;
}

std::vector<std::uint64_t> evaluation_episode_seeds(std::uint64_t seed, int episodes) {
  Rng rng = Rng::derive(seed, "grid-eval");
  std::vector<std::uint64_t> seeds(static_cast<std::size_t>(std::max(episodes, 0)));
  for (auto& s : seeds)
    s = rng.next_u64();
  return seeds;
}

GridSummary evaluate_grid(Env& env, Agent& agent, Encoder* encoder, const ContextSpace& space,
                          const std::vector<GridPoint>& grid, int episodes, std::uint64_t seed,
                          std::span<const float> pinned_latent, const WindowPlan& window) {
  if (episodes < 1)
    throw Error(fmt::format("evaluation: episodes must be >= 1, got {}", episodes));
  const EnvInfo& info = env.info();
  const int observation_dim = static_cast<int>(info.observation_space.dim());
  const int action_dim = static_cast<int>(info.action_space.dim());
  ContextualPolicy policy(&agent, encoder, space, observation_dim, action_dim, window);
  if (!pinned_latent.empty())
    policy.pin_latent(pinned_latent);

  // The same reset seeds at every point (common random numbers): points differ by their context
  // only, and a result is a function of (seed, point, episode index).
  const std::vector<std::uint64_t> episode_seeds = evaluation_episode_seeds(seed, episodes);

  GridSummary summary;
  PolicyEpisodes runner(env, policy);
  double in_sum = 0, ood_sum = 0;
  int in_count = 0, ood_count = 0;
  for (const GridPoint& point : grid) {
    GridResult out{point, {}};
    out.returns.reserve(episode_seeds.size());
    for (std::uint64_t episode_seed : episode_seeds)
      out.returns.push_back(runner.run(point.context, episode_seed));
    const double m = out.mean();
    if (point.in_train) {
      in_sum += m;
      ++in_count;
    } else {
      ood_sum += m;
      ++ood_count;
    }
    summary.points.push_back(std::move(out));
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  summary.in_dist_return = in_count > 0 ? in_sum / in_count : nan;
  summary.ood_return = ood_count > 0 ? ood_sum / ood_count : nan;
  return summary;
}

std::vector<float> mean_latent_at(Env& env, Agent& agent, Encoder* encoder,
                                  const ContextSpace& space, const Context& context, int episodes,
                                  std::uint64_t seed, const WindowPlan& window) {
  if (episodes < 1)
    throw Error(fmt::format("mean_latent_at: episodes must be >= 1, got {}", episodes));
  const EnvInfo& info = env.info();
  ContextualPolicy policy(&agent, encoder, space, static_cast<int>(info.observation_space.dim()),
                          static_cast<int>(info.action_space.dim()), window);
  if (policy.latent_dim() == 0)
    throw Error("the run's encoder has no latent z (latent_dim 0): there is no z to pin");
  Rng rng = Rng::derive(seed, "mean-latent");
  PolicyEpisodes runner(env, policy);
  std::vector<double> sum(static_cast<std::size_t>(policy.latent_dim()), 0.0);
  for (int e = 0; e < episodes; ++e) {
    runner.run(context, rng.next_u64(), /*until_window_full=*/true);
    const std::span<const float> z = policy.latent();
    for (std::size_t i = 0; i < z.size(); ++i)
      sum[i] += z[i];
  }
  std::vector<float> mean(sum.size());
  for (std::size_t i = 0; i < sum.size(); ++i)
    mean[i] = static_cast<float>(sum[i] / episodes);
  return mean;
}

std::string point_backend(const ContextSpace& space, const Context& context,
                          const std::string& backend) {
  if (const auto engine = space.find(kEngineFeature); engine && space[*engine].categorical())
    return space[*engine].value_text(context.values[*engine]);
  return backend;
}

void write_eval_csv(const std::filesystem::path& path, const ContextSpace& space,
                    const GridSummary& summary, const std::string& backend) {
  std::string text = "backend,";
  for (const ContextFeature& f : space.features())
    text += fmt::format("{},", f.name);
  text += "in_train,return_mean,return_std,episodes\n";
  for (const GridResult& r : summary.points) {
    text += point_backend(space, r.point.context, backend) + ",";
    for (double v : r.point.context.values)
      text += fmt::format("{:.6g},", v);
    text += fmt::format("{},{:.10g},{:.10g},{}\n", r.point.in_train ? 1 : 0, r.mean(), r.stddev(),
                        r.returns.size());
  }
  write_file_atomically(path, text);
}

namespace {

struct EvalEntry {
  std::string in_dist, ood, points, episodes, seed;  // JSON texts
};
using EvalTable = std::map<std::string, std::map<std::string, EvalEntry>>;

EvalTable read_eval_table(const std::filesystem::path& file) {
  EvalTable table;
  std::error_code ec;
  if (!std::filesystem::exists(file, ec))
    return table;
  const std::optional<std::string> text = read_text_file(file);
  const auto fail = [&](const std::string& why) -> EvalTable {
    throw Error(
        fmt::format("{}: {} (not an eval summary written by bcpo; move it away to start "
                    "a new one)",
                    file.string(), why));
  };
  if (!text)
    return fail("cannot be read");
  ConfigNode root;
  try {
    root = parse_yaml(*text, file.string());
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  if (!root.is_map())
    return fail("expected an object of backends");
  const auto text_of = [](const ConfigNode* n) {
    return n == nullptr || n->is_null() ? std::string("null") : n->text();
  };
  for (const auto& backend : root.entries()) {
    if (!backend.value.is_map())
      return fail("entry '" + backend.key + "' is not an object of grids");
    for (const auto& grid : backend.value.entries()) {
      if (!grid.value.is_map())
        return fail("entry '" + backend.key + "." + grid.key + "' is not an object");
      const ConfigNode& g = grid.value;
      table[backend.key][grid.key] = EvalEntry{
          text_of(g.find("in_dist_return")), text_of(g.find("ood_return")),
          text_of(g.find("points")), text_of(g.find("episodes")), text_of(g.find("seed"))};
    }
  }
  return table;
}

}  // namespace

void check_eval_summary(const std::filesystem::path& file) {
  read_eval_table(file);
}

void record_eval_summary(const std::filesystem::path& file, const std::string& backend,
                         const std::string& grid, const GridSummary& summary, int episodes,
                         std::uint64_t seed) {
  EvalTable table = read_eval_table(file);
  table[backend][grid] = EvalEntry{
      json_number(summary.in_dist_return, 10), json_number(summary.ood_return, 10),
      std::to_string(summary.points.size()), std::to_string(episodes), std::to_string(seed)};
  std::string text = "{";
  bool first_backend = true;
  for (const auto& [name, grids] : table) {
    text += fmt::format("{}\n  {}: {{", first_backend ? "" : ",", json_string(name));
    bool first_grid = true;
    for (const auto& [grid_name, e] : grids) {
      text += fmt::format(
          "{}\n    {}: {{\"in_dist_return\": {}, \"ood_return\": {}, \"points\": {}, "
          "\"episodes\": {}, \"seed\": {}}}",
          first_grid ? "" : ",", json_string(grid_name), e.in_dist, e.ood, e.points, e.episodes,
          e.seed);
      first_grid = false;
    }
    text += "\n  }";
    first_backend = false;
  }
  text += "\n}\n";
  write_file_atomically(file, text);
}

}  // namespace bcpo
