#!/usr/bin/env bash
# Scale of grids and reports (docs/grids.md): `bcpo grid --dry-run` of 10,000-run grids (every
# cell validated), and `bcpo report` over 1,000 finished runs, with and without its figures.
# The finished runs are fabricated (summary.json, metrics.csv, eval.csv, config.yaml and
# model/config.yaml as bcpo train writes them) so the measure is the report, not training.
#   bench/grid_scale.sh [REPEATS]   # median of REPEATS (default 3) timings each
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bcpo=${BCPO:-"$root/build/bin/bcpo"}
repeats=${1:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

median_seconds() {  # median wall time of "$@" over $repeats runs
  local times=()
  for ((i = 0; i < repeats; i++)); do
    local start end
    start=$(date +%s.%N)
    "$@" >/dev/null 2>&1 || { echo "grid_scale: failed: $*" >&2; exit 1; }
    end=$(date +%s.%N)
    times+=("$(awk -v a="$start" -v b="$end" 'BEGIN {print b - a}')")
  done
  printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR] = $1} END {printf "%.2f", a[int((NR + 1) / 2)]}'
}

python3 - "$tmp" "$root" <<'EOF'
import json, os, sys
tmp, root = sys.argv[1], sys.argv[2]
def lrs(n):
    return "[" + ", ".join(f"{1e-4 * (1 + i / n):.6g}" for i in range(n)) + "]"
seeds = lambda n: "[" + ", ".join(str(s) for s in range(n)) + "]"
for name, cells, nseeds in (("wide", 100, 100), ("deep", 1000, 10), ("done", 100, 10)):
    with open(f"{tmp}/{name}.yaml", "w") as f:
        f.write(f"name: {name}\nout: {tmp}/{name}\nconfigs: [{root}/configs/cartpole_sac.yaml]\n"
                f"axes:\n  agent.lr: {lrs(cells)}\nseeds: {seeds(nseeds)}\n")
# 1,000 finished runs for the report.
out = f"{tmp}/done"
runs = []
for c in range(100):
    lr = f"{1e-4 * (1 + c / 100):.6g}"
    for s in range(10):
        folder = f"{out}/cartpole_sac__lr={lr}/seed{s}"
        os.makedirs(f"{folder}/model")
        ret = 200 + c + 10 * s
        evals = [{"step": 2500 * k, "mean_return": ret * k / 4} for k in range(1, 5)]
        json.dump({"final_eval_return": ret, "in_dist_return": ret, "ood_return": ret - 20,
                   "wall_seconds": 10.0, "total_steps": 10000, "evaluations": evals},
                  open(f"{folder}/summary.json", "w"))
        with open(f"{folder}/metrics.csv", "w") as m:
            m.write("step,episode,return,length,steps_per_second\n")
            for k in range(1, 101):
                m.write(f"{100 * k},{k},{ret * k / 100},100,5000\n")
        with open(f"{folder}/eval.csv", "w") as e:
            e.write("backend,pole_length,in_train,return_mean,return_std,episodes\n")
            for k in range(10):
                e.write(f"mujoco,{0.25 + 0.25 * k},{int(1 <= k <= 5)},{ret - 5 * k},1,3\n")
        cfg = f"name: cartpole_sac\nseed: {s}\nagent: {{lr: {lr}}}\ncontext:\n  train:\n    pole_length: [0.5, 1.5]\n"
        open(f"{folder}/config.yaml", "w").write(cfg)
        open(f"{folder}/model/config.yaml", "w").write(cfg)
        runs.append({"index": len(runs), "config": f"{root}/configs/cartpole_sac.yaml",
                     "overrides": [f"agent.lr={lr}"], "seed": s,
                     "cell": f"cartpole_sac__lr={lr}", "folder": folder, "config_hash": ""})
json.dump({"name": "done", "file": f"{tmp}/done.yaml", "out": out, "max_retries": 0,
           "launcher": "local", "axes": ["agent.lr"], "runs": runs},
          open(f"{out}/grid.json", "w"), indent=1)
EOF

echo "| what | median of $repeats |"
echo "|---|---|"
echo "| \`bcpo grid --dry-run\`, 10,000 runs (100 cells x 100 seeds) | $(median_seconds "$bcpo" grid "$tmp/wide.yaml" --dry-run) s |"
echo "| \`bcpo grid --dry-run\`, 10,000 runs (1,000 cells x 10 seeds) | $(median_seconds "$bcpo" grid "$tmp/deep.yaml" --dry-run) s |"
echo "| \`bcpo report --no-figures\`, 1,000 finished runs (100 cells x 10 seeds) | $(median_seconds "$bcpo" report "$tmp/done" --no-figures) s |"
echo "| \`bcpo report\` with its figures, the same 1,000 runs | $(median_seconds "$bcpo" report "$tmp/done") s |"
"$bcpo" report "$tmp/done" >/dev/null 2>&1
ls "$tmp/done/figures" | grep -c png | xargs echo "figures written:"
