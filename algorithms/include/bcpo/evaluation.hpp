#pragma once
// Evaluation over a grid of contexts, shared by `bcpo eval`, the final evaluation of
// `bcpo train` (in_dist_return / ood_return in summary.json) and `bcpo embed`.
//
// Grids (make_context_grid):
//  - "ood" (the default), "in", "extreme": each feature's OOD / train / extreme range cut into
//    9 points (8 equal steps); for the locomotion kappa, "ood" is 0.5, 0.75, ..., 2.5.
//  - "A:B:STEP": scale factors A, A + STEP, ..., B (B included when on the grid) times each
//    feature's default value (for kappa, whose default is 1, the values themselves).
//  With one context feature the grid is its list of values; with several (CartPole), each feature
//  is varied along its list while the others stay at their defaults (one axis at a time), and the
//  default context is listed once.
//  A categorical feature (the mixture's engine) lists each category of its range (in, ood,
//  extreme) and stays at its default on an A:B:STEP grid.
//  A point is in-distribution when every feature lies inside this run's train range.
//
// Evaluation: deterministic policy, z = the encoder mean (ContextualPolicy with sample = false),
// `episodes` episodes per point from resets drawn from `seed`.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "bcpo/agent.hpp"
#include "bcpo/context.hpp"
#include "bcpo/contextual_policy.hpp"
#include "bcpo/encoder.hpp"
#include "bcpo/env.hpp"

namespace bcpo {

// One episode of the deterministic policy (z = the encoder mean) at `context`, from `seed`.
// With `until_window_full`, stops once the encoder's window is full (bcpo embed). Returns the
// undiscounted return; throws when the env runs past its time limit without ending the episode.
// With `sampled`, the policy acts as in training instead: sampled actions and a sampled z, both
// drawn from a stream of `seed` (the windows the encoder and the agent train on).
//
// An observer, when given, is called after the reset (step 0, `last` null) and after every step
// with the return so far; returning false ends the episode there (bcpo render --steps).
using EpisodeObserver =
    std::function<bool(int step, double episode_return, const StepResult* last)>;

class PolicyEpisodes {
 public:
  PolicyEpisodes(Env& env, ContextualPolicy& policy, bool sampled = false);
  double run(const Context& context, std::uint64_t seed, bool until_window_full = false,
             const EpisodeObserver& observer = {});

 private:
  Env& env_;
  ContextualPolicy& policy_;
  bool sampled_;
  long long step_limit_;
  Rng rng_;  // the sampled actions' and z's stream (deterministic actions draw nothing)
  Eigen::VectorXf observation_;
  StepResult result_;
  std::vector<float> action_;
};

// The reset seeds of an evaluation's episodes at every point (common random numbers): the n-th
// episode of every point starts from the n-th seed. bcpo render replays these episodes.
std::vector<std::uint64_t> evaluation_episode_seeds(std::uint64_t seed, int episodes);

struct GridPoint {
  Context context;
  bool in_train = false;
};

// Whether every feature of `context` lies inside `space`'s train ranges (to rounding).
bool in_train_range(const ContextSpace& space, const Context& context);

// Throws bcpo::Error naming the grid text when it is malformed or yields no point, or a point
// outside a feature's valid range.
std::vector<GridPoint> make_context_grid(const ContextSpace& space, const std::string& grid);

struct GridResult {
  GridPoint point;
  std::vector<double> returns;
  double mean() const;
  double stddev() const;  // population standard deviation over the episodes
};

struct GridSummary {
  std::vector<GridResult> points;
  double in_dist_return = 0;  // mean over in-distribution points (NaN when none)
  double ood_return = 0;      // mean over the other points (NaN when none)
};

// With a non-empty `pinned_latent` the agent acts on that z at every point instead of the one
// its encoder infers (ContextualPolicy::pin_latent). `window`: the run's window start and
// actions (RunComponents::window).
GridSummary evaluate_grid(Env& env, Agent& agent, Encoder* encoder, const ContextSpace& space,
                          const std::vector<GridPoint>& grid, int episodes, std::uint64_t seed,
                          std::span<const float> pinned_latent = {}, const WindowPlan& window = {});

// The mean over `episodes` episodes (resets from `seed`) of the z the deterministic policy's
// encoder infers at `context` once its window is full: the "z of a context" a pinned evaluation
// uses. Throws when the encoder has no latent.
std::vector<float> mean_latent_at(Env& env, Agent& agent, Encoder* encoder,
                                  const ContextSpace& space, const Context& context, int episodes,
                                  std::uint64_t seed, const WindowPlan& window = {});

// eval.csv: one row per point: the backend that simulated it (for a mixture run, the point's
// engine), the context values (a column per feature; a categorical's index), in_train (0/1),
// return_mean, return_std, episodes.
void write_eval_csv(const std::filesystem::path& path, const ContextSpace& space,
                    const GridSummary& summary, const std::string& backend);

// RUN_DIR/eval_summary.json gathers every grid evaluation of a run, one entry per backend and
// grid, so the returns of several engines sit side by side:
//   {"mujoco": {"ood": {"in_dist_return": 500, "ood_return": 431.2, "points": 25,
//                       "episodes": 3, "seed": 0}},
//    "bullet": {"ood": {...}}}
// record_eval_summary replaces the (backend, grid) entry and keeps the others; the file is
// rewritten atomically. A file that is not such an object is an error naming it (it is not
// overwritten).
void record_eval_summary(const std::filesystem::path& file, const std::string& backend,
                         const std::string& grid, const GridSummary& summary, int episodes,
                         std::uint64_t seed);
// Throws the error record_eval_summary would for `file` (not an eval summary, a folder); a
// missing file is fine. For commands that write other files first.
void check_eval_summary(const std::filesystem::path& file);

// The backend each grid point ran on: the point's engine for a context space with a categorical
// `engine` feature, else `backend`.
std::string point_backend(const ContextSpace& space, const Context& context,
                          const std::string& backend);

}  // namespace bcpo
