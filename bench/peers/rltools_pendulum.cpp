// The RLtools side of bench/rltools_peer.sh: SAC or TD3 on RLtools' own Pendulum, with the
// sizes bcpo's side is given (compile-time in RLtools: -DPEER_SAC or -DPEER_TD3, -DPEER_HIDDEN,
// -DPEER_BATCH, -DPEER_STEPS, -DPEER_WARMUP; -DRL_TOOLS_BACKEND_ENABLE_OPENBLAS for the OpenBLAS
// build). Not part of the build: it needs an RLtools clone (header-only) and is compiled by the
// script. Times the training loop alone, then runs a deterministic evaluation (not timed with
// it) and prints one JSON line, with the BLAS kernels that ran.
#if defined(RL_TOOLS_BACKEND_ENABLE_OPENBLAS)
// What RLtools' BLAS benchmark targets define: the layers go through cblas_sgemm.
#define RL_TOOLS_NN_DISABLE_GENERIC_FORWARD_BACKWARD
#endif
// RLtools needs its headers in this order (operations after the types they act on).
// clang-format off
#include <rl_tools/operations/cpu_mux.h>
#include <rl_tools/nn/optimizers/adam/instance/operations_generic.h>
#include <rl_tools/nn/operations_cpu_mux.h>
#if defined(PEER_SAC)
#include <rl_tools/nn/layers/sample_and_squash/operations_generic.h>
#elif defined(PEER_TD3)
#include <rl_tools/nn/layers/td3_sampling/operations_generic.h>
#else
#error "define PEER_SAC or PEER_TD3"
#endif
#include <rl_tools/rl/environments/pendulum/operations_cpu.h>
#include <rl_tools/nn_models/mlp/operations_generic.h>
#include <rl_tools/nn_models/sequential/operations_generic.h>
#include <rl_tools/nn_models/random_uniform/operations_generic.h>
#include <rl_tools/nn/optimizers/adam/operations_generic.h>
#if defined(PEER_SAC)
#include <rl_tools/rl/algorithms/sac/loop/core/config.h>
#include <rl_tools/rl/algorithms/sac/loop/core/operations_generic.h>
#else
#include <rl_tools/rl/algorithms/td3/loop/core/config.h>
#include <rl_tools/rl/algorithms/td3/loop/core/operations_generic.h>
#endif
#include <rl_tools/rl/utils/evaluation/operations_generic.h>
// clang-format on

#include <chrono>
#include <cstdio>
#include <cstdlib>

#if defined(RL_TOOLS_BACKEND_ENABLE_OPENBLAS)
// Which kernels OpenBLAS picked at load time (OPENBLAS_CORETYPE overrides its CPU detection):
// printed so that a table says what the peer actually ran.
extern "C" char* openblas_get_corename(void);
static const char* blas_kernels() {
  return openblas_get_corename();
}
#else
static const char* blas_kernels() {
  return "none (RLtools' generic CPU kernels)";
}
#endif

#ifndef PEER_HIDDEN
#define PEER_HIDDEN 64
#endif
#ifndef PEER_BATCH
#define PEER_BATCH 100
#endif
#ifndef PEER_STEPS
#define PEER_STEPS 20000
#endif
#ifndef PEER_WARMUP
#define PEER_WARMUP 100
#endif

namespace rlt = rl_tools;

namespace peer {
using Device = rlt::devices::DEVICE_FACTORY<>;
using Rng = Device::SPEC::RANDOM::ENGINE<>;
using Index = typename Device::index_t;
using Policy = rlt::numeric_types::Policy<float>;
using PendulumSpec = rlt::rl::environments::pendulum::Specification<
    float, Index, rlt::rl::environments::pendulum::DefaultParameters<float>>;
using Env = rlt::rl::environments::Pendulum<PendulumSpec>;

#if defined(PEER_SAC)
constexpr const char* kAlgorithm = "sac";
namespace loop = rlt::rl::algorithms::sac::loop::core;
#else
constexpr const char* kAlgorithm = "td3";
namespace loop = rlt::rl::algorithms::td3::loop::core;
#endif

// RLtools' defaults (gamma 0.99, tau 0.005, Adam 1e-3; SAC: learned alpha from 0.5; TD3: delay
// 2, target noise 0.2 clipped at 0.5, exploration 0.1) with our sizes.
struct Parameters : loop::DefaultParameters<Policy, Index, Env> {
#if defined(PEER_SAC)
  struct SAC_PARAMETERS
      : rlt::rl::algorithms::sac::DefaultParameters<Policy, Index, Env::ACTION_DIM> {
#else
  struct TD3_PARAMETERS : rlt::rl::algorithms::td3::DefaultParameters<Policy, Index> {
#endif
    static constexpr Index ACTOR_BATCH_SIZE = PEER_BATCH;
    static constexpr Index CRITIC_BATCH_SIZE = PEER_BATCH;
  };
  static constexpr Index STEP_LIMIT = PEER_STEPS;
  static constexpr Index REPLAY_BUFFER_CAP = PEER_STEPS + 1;  // every step, as bcpo's side
  static constexpr Index N_WARMUP_STEPS = PEER_WARMUP;
  static constexpr Index N_WARMUP_STEPS_CRITIC = PEER_WARMUP;
  static constexpr Index N_WARMUP_STEPS_ACTOR = PEER_WARMUP;
  static constexpr Index ACTOR_NUM_LAYERS = 3;  // two hidden layers
  static constexpr Index ACTOR_HIDDEN_DIM = PEER_HIDDEN;
  static constexpr Index CRITIC_NUM_LAYERS = 3;
  static constexpr Index CRITIC_HIDDEN_DIM = PEER_HIDDEN;
};
using Config = loop::Config<Policy, Index, Rng, Env, Parameters, loop::ConfigApproximatorsMLP>;
using State = Config::State<Config>;
constexpr Index kEvalEpisodes = 10;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace peer

int main(int argc, char** argv) {
  using namespace peer;
  const Index seed = argc > 1 ? static_cast<Index>(std::atoi(argv[1])) : 0;
  Device device;
  rlt::malloc(device);
  rlt::init(device);
  static State state;  // large (the replay buffer): not on the stack
  rlt::malloc(device, state);
  rlt::init(device, state, seed);
  const auto train_start = std::chrono::steady_clock::now();
  while (!rlt::step(device, state)) {
  }
  const double train_seconds = seconds_since(train_start);
  const auto steps = static_cast<long>(state.step);

  // The trained actor at a batch of kEvalEpisodes, forward only, evaluated deterministically.
  using EvalSpec =
      rlt::rl::utils::evaluation::Specification<Policy, Index, Env, kEvalEpisodes,
                                                Config::CORE_PARAMETERS::EPISODE_STEP_LIMIT>;
  rlt::rl::utils::evaluation::Result<EvalSpec> result;
  using EvalActor =
      typename Config::NN::ACTOR_TYPE::template CHANGE_BATCH_SIZE<Index, kEvalEpisodes>::
          template CHANGE_CAPABILITY<rlt::nn::capability::Forward<Config::DYNAMIC_ALLOCATION>>;
  EvalActor actor;
  rlt::malloc(device, actor);
  rlt::copy(device, device, rlt::get_actor(state), actor);
  Env env;
  Env::Parameters env_parameters;
  rlt::init(device, env);
  rlt::initial_parameters(device, env, env_parameters);
  Rng rng;
  rlt::malloc(device, rng);
  rlt::init(device, rng, seed + 1000);
  rlt::rl::environments::DummyUI ui;
  rlt::Mode<rlt::mode::Evaluation<>> mode;
  const auto eval_start = std::chrono::steady_clock::now();
  rlt::evaluate(device, env, ui, actor, result, rng, mode);
  const double eval_seconds = seconds_since(eval_start);
  std::printf(
      "{\"algorithm\": \"%s\", \"blas_kernels\": \"%s\", \"hidden\": %d, \"batch\": %d, \"steps\": "
      "%ld, "
      "\"train_seconds\": %.4f, \"steps_per_second\": %.1f, \"eval_seconds\": %.4f, "
      "\"final_eval_return\": %.2f}\n",
      kAlgorithm, blas_kernels(), PEER_HIDDEN, PEER_BATCH, steps, train_seconds,
      steps / train_seconds, eval_seconds, static_cast<double>(result.returns_mean));
  rlt::free(device, actor);
  rlt::free(device, state);
  return 0;
}
