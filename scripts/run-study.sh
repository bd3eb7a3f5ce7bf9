#!/usr/bin/env bash
# A thin wrapper over `bcpo grid`: each config for each seed (two runs at a time), then the
# comparison table of scripts/summarize_runs.py and `bcpo report`. Usage:
#   scripts/run-study.sh OUT_DIR "SEEDS" CONFIG... [-- override ...]
# e.g. scripts/run-study.sh runs/study "0 1 2" configs/cartpole_{bcpo,dr,oracle}.yaml
# Run folders: OUT_DIR/<config file stem>/seed<seed>/. JOBS=N sets the parallelism (default 2).
# Re-running skips finished runs and resumes interrupted ones. For axes and zip groups, write a
# grid file (docs/grids.md).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bcpo=${BCPO:-"$root/build/bin/bcpo"}
out=$1 seeds=$2
shift 2
configs=()
while [[ $# -gt 0 && $1 != "--" ]]; do configs+=("$(realpath "$1")"); shift; done
[[ ${1:-} == "--" ]] && shift
[[ -x $bcpo ]] || { echo "run-study: $bcpo not found; build first (scripts/build.sh)" >&2; exit 2; }
mkdir -p "$out"
grid="$out/study.grid.yaml"
{
  echo "name: $(basename "$out")"
  echo "out: $(realpath "$out")"
  echo "configs:"
  for c in "${configs[@]}"; do echo "  - '$c'"; done
  echo "seeds: [$(echo "$seeds" | xargs | tr ' ' ',')]"
  if [[ $# -gt 0 ]]; then
    echo "overrides:"
    for o in "$@"; do echo "  ${o%%=*}: ${o#*=}"; done
  fi
  echo "launcher: {name: local, jobs: ${JOBS:-2}}"
} >"$grid"
status=0
"$bcpo" grid "$grid" || status=$?
python3 "$root/scripts/summarize_runs.py" "$out"/*/
"$bcpo" report "$out" --by config >/dev/null && echo "report: $out/report.md"
exit "$status"
