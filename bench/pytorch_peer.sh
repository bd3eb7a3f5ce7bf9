#!/usr/bin/env bash
# The "x PyTorch" figure with its command: SAC updates per second of `bcpo bench sac` and of the
# same update in PyTorch (bench/peers/pytorch_sac_update.py), one thread each, alternating in one
# loop. PyTorch runs with OpenBLAS (or its own BLAS) choosing its own kernels: the machine's
# OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are unset for it alone.
#
#   bench/pytorch_peer.sh [--prefix DIR] [--repeats N] [--batch B] [--updates N] [--python PY]
#
# --prefix  an installed bcpo (default: build/ here); --python: an interpreter that imports
# torch (default python3). PyTorch is not a Debian 12 package: where it is missing the script
# says so and exits 0 without a figure.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
prefix="" repeats=5 batch=256 updates=1000 python=python3
while [ $# -gt 0 ]; do
  case $1 in
    --prefix) prefix=$2; shift 2 ;;
    --repeats) repeats=$2; shift 2 ;;
    --batch) batch=$2; shift 2 ;;
    --updates) updates=$2; shift 2 ;;
    --python) python=$2; shift 2 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "pytorch_peer: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
bcpo=${prefix:+$prefix/bin/bcpo}
bcpo=${bcpo:-$root/build/bin/bcpo}
[ -x "$bcpo" ] || { echo "pytorch_peer: no bcpo at $bcpo (build it, or give --prefix)" >&2; exit 2; }
peer=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
  MKL_NUM_THREADS=1 "$python" "$root/bench/peers/pytorch_sac_update.py" --batch "$batch"
  --updates "$updates")
if ! "$python" -c 'import torch' 2>/dev/null; then
  echo "pytorch_peer: skipped: '$python' cannot import torch (PyTorch is not in Debian 12; give --python an interpreter that has it)"
  exit 0
fi
field() { sed -n "s/.*\"$1\": *\([-0-9.eE+]*\).*/\1/p" | head -1; }
ours=() theirs=()
for r in $(seq 1 "$repeats"); do
  t=$("${peer[@]}" --seed "$r" | field updates_per_second)
  b=$("$bcpo" bench sac --batch "$batch" --updates "$updates" --repeats 1 --threads 1 --json | field updates_per_second)
  echo "repeat $r: bcpo $b updates/s, PyTorch $t" >&2
  ours+=("$b") theirs+=("$t")
done
"$python" - "${ours[*]}" "${theirs[*]}" <<'PY'
import statistics, sys
ours = [float(x) for x in sys.argv[1].split()]
theirs = [float(x) for x in sys.argv[2].split()]
ratios = [a / b for a, b in zip(ours, theirs)]
print(f"SAC [256, 256]: bcpo {statistics.median(ours):.0f} updates/s, PyTorch {statistics.median(theirs):.0f}; "
      f"ratio {statistics.median(ratios):.2f} [{min(ratios):.2f}-{max(ratios):.2f}] over {len(ratios)} pairs")
PY
