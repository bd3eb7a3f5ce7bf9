#pragma once
// Engine transfer: the env a trained run is evaluated (or drawn) on when another physics backend
// simulates its task. `bcpo eval --backend`, `bcpo render --backend` and the Python package's
// evaluate(backend=...) share it.
//
// A run trained on one engine gets its env section rebuilt for the other backend from the keys
// that backend also declares (the others, the trained backend's own, are listed in
// dropped_keys); the two envs must be interchangeable for the policy (env_difference). A run
// trained on the mixture keeps its env and pins the engine feature to the backend instead.
#include <memory>
#include <string>
#include <vector>

#include "bcpo/context.hpp"
#include "bcpo/env.hpp"
#include "bcpo/run_model.hpp"

namespace bcpo {

struct TransferEnv {
  std::shared_ptr<Env> env;
  std::string backend;                    // the backend that simulates it
  ContextSpace grid_space;                // the space to cut grids from (a pinned engine)
  std::vector<std::string> dropped_keys;  // "env.<key>": the trained backend's own keys
};

// `backend` empty or the run's own: the run's eval env. Throws bcpo::Error naming the backend
// when it cannot simulate the task, differs from the trained env, or is not one of a mixture's.
TransferEnv env_on_backend(const RunModel& model, const std::string& backend);

}  // namespace bcpo
