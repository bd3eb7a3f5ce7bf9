#!/usr/bin/env bash
# The main job on the embedded default config (README command 1): builds, lists the plugins,
# validates the default and trains it: BCPO (kl bottleneck encoder + SAC) on CartPole with the
# paper's 3-D context, a few minutes on 2 cores, ending with the evaluation table over the context
# grid and the in-distribution and out-of-distribution returns. Extra arguments are overrides,
# e.g. `scripts/run-main.sh train.total_steps=5000 seed=1` or `'encoder={name: dr}'` (the baseline).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-"$root/build"}
bash "$root/scripts/build.sh"
bcpo="$build_dir/bin/bcpo"
"$bcpo" plugins
echo
"$bcpo" config check "$@" >/dev/null && echo "default config: valid (bcpo config check prints it)"
"$bcpo" train "$@" --out "$root/runs/cartpole_default/main" --overwrite
