#!/usr/bin/env bash
# Trains each config for each seed (two runs at a time) and prints the comparison table of
# scripts/summarize_runs.py. Usage:
#   scripts/run-study.sh OUT_DIR "SEEDS" CONFIG... [-- override ...]
# e.g. scripts/run-study.sh runs/study "0 1 2" configs/cartpole_{bcpo,dr,oracle}.yaml
# Run folders: OUT_DIR/<config name>/seed<seed>/. JOBS=N sets the parallelism (default 2).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bcpo=${BCPO:-"$root/build/bin/bcpo"}
out=$1 seeds=$2
shift 2
configs=()
while [[ $# -gt 0 && $1 != "--" ]]; do configs+=("$1"); shift; done
[[ ${1:-} == "--" ]] && shift
overrides=("$@")
[[ -x $bcpo ]] || { echo "run-study: $bcpo not found; build first (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
train_one() {
  local config=$1 seed=$2 dir=$3
  mkdir -p "$dir"
  if "$bcpo" train "$config" seed="$seed" "${overrides[@]}" --quiet --overwrite --out "$dir" \
      >"$dir/train.log" 2>&1; then
    echo "done: $dir ($(grep wall_seconds "$dir/train.log"))"
  else
    echo "FAILED: $dir (see $dir/train.log)" >&2
  fi
}
running=0
for config in "${configs[@]}"; do
  name=$(basename "$config" .yaml)
  for seed in $seeds; do
    if (( running >= ${JOBS:-2} )); then
      wait -n || true
      running=$((running - 1))
    fi
    train_one "$config" "$seed" "$out/$name/seed$seed" &
    running=$((running + 1))
  done
done
wait
python3 "$root/scripts/summarize_runs.py" "$out"/*/
