#!/usr/bin/env bash
# The main job on the embedded default config (README command 1): builds, lists the plugins,
# validates the default (CartPole with the paper's 3-D context) and trains it: SAC over uniformly
# drawn contexts, the domain-randomization baseline, a few minutes on 2 cores. Extra arguments
# are overrides, e.g. `scripts/run-main.sh train.total_steps=5000 seed=1`.
# The BCPO encoders and the in/out-of-distribution evaluation join when they land.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-"$root/build"}
bash "$root/scripts/build.sh"
bcpo="$build_dir/bin/bcpo"
"$bcpo" plugins
echo
"$bcpo" config check "$@" >/dev/null && echo "default config: valid (bcpo config check prints it)"
"$bcpo" train "$@" --out "$root/runs/cartpole_default/main" --overwrite
