#!/usr/bin/env bash
# Every task on every physics backend that simulates it, in one loop, alternating backends within
# each repeat so machine load falls on all of them alike: `bcpo bench env` env steps/s, bare
# physics steps/s and their ratio, then the median of each over the repeats.
#
#   bench/engines.sh [REPEATS] [STEPS]      (defaults 3 and 5000; BCPO=path/to/bcpo)
# Each call times 3 repeats and reports their median (the first pays for warm-up).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bcpo=${BCPO:-"$root/build/bin/bcpo"}
repeats=${1:-3}
steps=${2:-5000}
declare -A backends=(
  [cartpole]="mujoco bullet box2d" [hopper]="mujoco bullet box2d" [walker2d]="mujoco bullet box2d"
  [halfcheetah]="mujoco bullet box2d" [ant]="mujoco bullet" [humanoid]="mujoco bullet")
results=$(mktemp)
trap 'rm -f "$results"' EXIT
for task in cartpole hopper walker2d halfcheetah ant humanoid; do
  for ((r = 0; r < repeats; ++r)); do
    for backend in ${backends[$task]}; do
      "$bcpo" bench env "$task" --backend "$backend" --steps "$steps" --repeats 3 --json |
        python3 -c "import json,sys; d=json.load(sys.stdin); print('$task', '$backend', d['env_steps_per_second'], d['physics_steps_per_second'], d['ratio'])" >> "$results"
    done
  done
done
python3 - "$results" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    task, backend, env, phys, ratio = line.split()
    rows.setdefault((task, backend), []).append((float(env), float(phys), float(ratio)))
print(f"{'task':12} {'backend':8} {'env steps/s':>12} {'physics steps/s':>16} {'ratio':>6}")
for (task, backend), v in rows.items():
    med = [statistics.median(x[i] for x in v) for i in range(3)]
    print(f"{task:12} {backend:8} {med[0]:12.0f} {med[1]:16.0f} {med[2]:6.2f}")
PY
