#!/usr/bin/env bash
# The sim-to-sim study (docs/results.md): each method trained on each engine and on the mixture
# of all three, then every run evaluated on every engine over the OOD grid (which holds the
# in-distribution points too). Resumable: a run with summary.json is not trained again, one
# stopped on its way resumes from its checkpoint, an engine it was already evaluated on (a
# .evaluated_<engine> marker) is not evaluated again. Usage:
#   scripts/sim2sim-study.sh OUT_DIR TASK "SEEDS" [METHOD...] [-- override ...]
# e.g. scripts/sim2sim-study.sh runs/sim2sim cartpole "0 1 2" bcpo dr oracle
# Methods name configs/<task>_<method>.yaml. Run folders: OUT_DIR/<method>_<engine>/seed<seed>/.
# ENGINES (default "mujoco bullet box2d"), EPISODES (per grid point, default 3), JOBS (default 2).
# Then: python3 scripts/sim2sim_table.py OUT_DIR and bcpo plot OUT_DIR/*/ --out FIGURES.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bcpo=${BCPO:-"$root/build/bin/bcpo"}
out=$1 task=$2 seeds=$3
shift 3
methods=()
while [[ $# -gt 0 && $1 != "--" ]]; do methods+=("$1"); shift; done
[[ ${1:-} == "--" ]] && shift
overrides=("$@")
(( ${#methods[@]} > 0 )) || methods=(bcpo dr)
read -r -a engines <<<"${ENGINES:-mujoco bullet box2d}"
episodes=${EPISODES:-3}
[[ -x $bcpo ]] || { echo "sim2sim-study: $bcpo not found; build first (scripts/build.sh)" >&2; exit 2; }
engine_list=$(IFS=,; echo "${engines[*]}")

one_run() {
  local method=$1 train_on=$2 seed=$3
  local dir="$out/${method}_${train_on}/seed$seed"
  local config="$root/configs/${task}_${method}.yaml"
  local backend=(env.backend="$train_on")
  [[ $train_on == mixture ]] && backend=(env.backend=mixture "env.backends=[$engine_list]")
  mkdir -p "$dir"
  if [[ ! -f $dir/summary.json && -f $dir/checkpoint.bcpo && -f $dir/config.yaml ]]; then
    # Stopped on its way (a session ended): continue from its checkpoint.
    if ! "$bcpo" train --resume "$dir" --quiet >>"$dir/train.log" 2>&1; then
      echo "FAILED: resume of $dir (see $dir/train.log)" >&2
      return 0
    fi
  elif [[ ! -f $dir/summary.json ]]; then
    if ! "$bcpo" train "$config" seed="$seed" "${backend[@]}" "${overrides[@]}" --quiet \
        --overwrite --out "$dir" >"$dir/train.log" 2>&1; then
      echo "FAILED: $dir (see $dir/train.log)" >&2
      return 0
    fi
  fi
  for engine in "${engines[@]}"; do
    # Every engine the same way (seed 0), the run's own included.
    [[ -f $dir/.evaluated_$engine ]] && continue
    if "$bcpo" eval "$dir" --backend "$engine" --episodes "$episodes" >>"$dir/eval.log" 2>&1; then
      touch "$dir/.evaluated_$engine"
    else
      echo "FAILED: eval of $dir on $engine (see $dir/eval.log)" >&2
    fi
  done
  echo "done: $dir ($(grep wall_seconds "$dir/train.log" || true))"
}

running=0
for seed in $seeds; do
  for method in "${methods[@]}"; do
    for train_on in "${engines[@]}" mixture; do
      if (( running >= ${JOBS:-2} )); then
        wait -n || true
        running=$((running - 1))
      fi
      one_run "$method" "$train_on" "$seed" &
      running=$((running + 1))
    done
  done
done
wait
