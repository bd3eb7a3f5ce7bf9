#!/usr/bin/env bash
# `bcpo plot` on fabricated run folders: 2 methods x 2 seeds with a 1-D context (kappa), each
# evaluated on two engines, and a
# CartPole-like run with a 3-D context grid. Checks every figure is a real PNG, the notes for
# figures without data, and that a folder that is not a run folder is an error naming it.
# Usage: test_plot.sh BCPO_EXE
set -euo pipefail
exe=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
root="$tmp/runs with space"

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# make_run DIR NAME SEED ENCODER(empty for none) OFFSET
make_run() {
  local dir=$1 name=$2 seed=$3 encoder=$4 offset=$5
  mkdir -p "$dir"
  {
    echo "name: $name"
    echo "seed: $seed"
    if [ -n "$encoder" ]; then
      echo "encoder:"
      echo "  name: $encoder"
      echo "  latent_dim: 3"
    fi
    echo "env:"
    echo "  backend: mujoco"
    echo "context:"
    echo "  train:"
    echo "    kappa: [1.0, 2.0]"
    echo "  eval:"
    echo "    kappa: [0.5, 3.0]"
  } >"$dir/config.yaml"
  local bcpo_header="" mi=0
  if [ -n "$encoder" ] && [ "$encoder" != dr ]; then
    # With a held-out estimate beside the in-sample one (train.mi_heldout_every).
    bcpo_header=",beta,window,encoder_loss,encoder_kl,mi_estimate,fano_bound,mi_heldout"
    mi=1
  fi
  awk -v seed="$seed" -v off="$offset" -v mi="$mi" -v hdr="$bcpo_header" 'BEGIN {
    srand(seed + 1)
    print "step,episode,return,length,context_kappa,steps_per_second,updates,critic_loss" hdr
    for (i = 1; i <= 60; i++) {
      step = i * 100; ret = off + 200 * (1 - exp(-i / 20)) + 20 * rand()
      k = 1 + rand(); line = step "," i "," ret ",100," k ",5000," (i > 5 ? step - 500 : 0)
      if (i <= 5) { line = line ","; if (mi) line = line ",,,,,,," }
      else {
        line = line "," 1 / i
        if (mi) line = line ",0.01,8," 1 / i "," 0.5 + rand() * 0.1 "," log(1 + i / 10) ",0.8," 0.8 * log(1 + i / 10)
      }
      print line
    }
  }' >"$dir/metrics.csv"
  awk -v off="$offset" -v seed="$seed" 'BEGIN {
    srand(seed + 7)
    printf "{\n  \"total_steps\": 6000,\n  \"wall_seconds\": 3.5,\n"
    printf "  \"final_eval_return\": %g,\n  \"evaluations\": [", off + 190
    for (i = 1; i <= 6; i++)
      printf "%s{\"step\": %d, \"mean_return\": %g}", (i > 1 ? ", " : ""), i * 1000,
             off + 190 * (1 - exp(-i / 2)) + 10 * rand()
    printf "],\n  \"in_dist_return\": %g,\n  \"ood_return\": %g\n}\n", off + 180, off + 120
  }' >"$dir/summary.json"
  awk -v off="$offset" -v seed="$seed" 'BEGIN {
    srand(seed + 3)
    print "kappa,in_train,return_mean,return_std,episodes"
    for (k = 0.5; k <= 3.001; k += 0.25) {
      d = (k < 1 ? 1 - k : (k > 2 ? k - 2 : 0))
      print k "," (d == 0 ? 1 : 0) "," off + 200 - 80 * d + 5 * rand() ",10,5"
    }
  }' >"$dir/eval.csv"
  # Evaluated on two engines (bcpo eval --backend): the sim2sim figure's data.
  printf '{"mujoco": {"ood": {"in_dist_return": %d, "ood_return": %d}}, "bullet": {"ood": {"in_dist_return": %d, "ood_return": %d}}}\n' \
    $((offset + 180)) $((offset + 120 + seed)) $((offset + 150)) $((offset + 90 + seed)) >"$dir/eval_summary.json"
  if [ "$mi" = 1 ]; then
    awk -v seed="$seed" 'BEGIN {
      srand(seed + 5)
      print "context_kappa,in_train,episode,z0,z1,z2"
      for (i = 1; i <= 80; i++) {
        k = 0.5 + 2.5 * rand()
        print k "," (k >= 1 && k <= 2 ? 1 : 0) "," i "," k + 0.1 * rand() "," \
          (0.1 * rand() - k) "," 0.05 * rand()
      }
    }' >"$dir/embedding.csv"
  fi
}

make_run "$root/dr/seed1" pendulum_dr 1 "" 0
make_run "$root/dr/seed2" pendulum_dr 2 "" 0
make_run "$root/bcpo_kl/seed1" pendulum_bcpo_kl 1 kl 40
make_run "$root/bcpo_kl/seed2" pendulum_bcpo_kl 2 kl 40

out="$tmp/plots out"
set +e
log=$("$exe" plot "$root/dr/seed1" "$root/dr/seed2" "$root/bcpo_kl" --out "$out" 2>&1)
rc=$?
set -e
echo "$log"
if echo "$log" | grep -q "needs python3 with matplotlib"; then
  fail "matplotlib is missing (scripts/install-deps.sh installs python3-matplotlib)"
fi
[ "$rc" -eq 0 ] || fail "bcpo plot exited $rc"

check_png() {
  local file=$1
  [ -f "$file" ] || fail "$file was not written"
  local magic
  magic=$(head -c 8 "$file" | od -An -tx1 | tr -d ' \n')
  [ "$magic" = "89504e470d0a1a0a" ] || fail "$file is not a PNG (magic $magic)"
  local size
  size=$(wc -c <"$file")
  [ "$size" -gt 10000 ] || fail "$file is only $size bytes"
  echo "$log" | grep -qF "$file" || fail "the written path $file was not printed"
}
for figure in learning_curves ood_vs_context embedding mi_vs_fano sim2sim performance_profile; do
  check_png "$out/$figure.png"
done
echo "$log" | grep -qF "mi_vs_fano.png shows the held-out I(C;Z) estimate of 2 run(s)" ||
  fail "the I(C;Z) figure does not show the runs' held-out estimates"

# --groups (what bcpo report passes): the groups and labels of the file, not the config names.
printf '{"groups": [{"label": "cell A", "runs": ["%s", "%s"]}, {"label": "cell B", "runs": ["%s"]}]}\n' \
  "$root/dr/seed1" "$root/dr/seed2" "$root/bcpo_kl/seed1" >"$tmp/groups.json"
log=$("$exe" plot --groups "$tmp/groups.json" --out "$tmp/grouped" 2>&1) ||
  fail "bcpo plot --groups: $log"
check_png "$tmp/grouped/performance_profile.png"
check_png "$tmp/grouped/learning_curves.png"
printf '{"groups": [{"label": "x", "runs": ["%s"]}]}\n' "$tmp" >"$tmp/bad_groups.json"
set +e
log=$("$exe" plot --groups "$tmp/bad_groups.json" --out "$tmp/none" 2>&1)
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "a group naming a non-run folder exited $rc, not 2"
echo "$log" | grep -qF "group 'x'" || fail "the error does not name the group: $log"

# CartPole-like: three context features; the grid varies one at a time around the defaults.
cart="$root/cartpole/seed0"
mkdir -p "$cart"
printf 'name: cartpole_dr\nseed: 0\ncontext:\n  train:\n    pole_mass: [0.075, 0.2]\n    pole_length: [0.375, 1.0]\n    cart_mass: [0.75, 2.0]\n' \
  >"$cart/config.yaml"
awk 'BEGIN {
  print "step,episode,return,length,context_pole_mass,context_pole_length,context_cart_mass,steps_per_second,updates"
  for (i = 1; i <= 30; i++) print i * 50 "," i "," 10 + i * 3 ",50,0.1,0.5,1.0,9000,0"
}' >"$cart/metrics.csv"
printf '{"total_steps": 1500, "wall_seconds": 1, "final_eval_return": 90, "evaluations": [{"step": 1500, "mean_return": 90}]}\n' \
  >"$cart/summary.json"
awk 'BEGIN {
  print "pole_mass,pole_length,cart_mass,in_train,return_mean,return_std,episodes"
  for (i = 0; i < 5; i++) {
    pm = 0.05 + 0.05 * i; pl = 0.25 + 0.25 * i; cm = 0.5 + 0.5 * i
    print pm ",0.75,1.5," (pm >= 0.075 && pm <= 0.2) "," 400 - 100 * i ",5,3"
    print "0.15," pl ",1.5," (pl >= 0.375 && pl <= 1) "," 300 + 20 * i ",5,3"
    print "0.15,0.75," cm "," (cm >= 0.75 && cm <= 2) "," 350 - 10 * i ",5,3"
  }
}' >"$cart/eval.csv"
out2="$tmp/cart"
log=$("$exe" plot "$cart" --out "$out2" 2>&1) || fail "bcpo plot on the CartPole run: $log"
echo "$log"
check_png "$out2/learning_curves.png"
check_png "$out2/ood_vs_context.png"
for figure in embedding mi_vs_fano sim2sim; do
  [ ! -e "$out2/$figure.png" ] || fail "$figure.png written without data"
  echo "$log" | grep -q "skipping $figure.png" || fail "no note for skipping $figure.png"
done

# Snapshot folders (bcpo embed RUN --snapshot S writes there): the embedding of each, labelled
# with its step; a run's snapshots/ folder stands for all of them.
for step in 1000 6000; do
  snap="$root/bcpo_kl/seed1/snapshots/step_$step"
  mkdir -p "$snap"
  cp "$root/bcpo_kl/seed1/config.yaml" "$root/bcpo_kl/seed1/embedding.csv" "$snap/"
done
out3="$tmp/snapshots"
log=$("$exe" plot "$root/bcpo_kl/seed1/snapshots" --out "$out3" 2>&1) ||
  fail "bcpo plot on snapshot folders: $log"
echo "$log"
check_png "$out3/embedding.png"
echo "$log" | grep -q "skipping learning_curves.png" ||
  fail "snapshot folders have no metrics, yet no note for learning_curves.png"
labels=$(/usr/bin/env python3 -c "
import sys; sys.path.insert(0, sys.argv[1])
import bcpo_plot
print(bcpo_plot.Run(sys.argv[2]).seed_label())" "$(dirname "$0")/../scripts" \
  "$root/bcpo_kl/seed1/snapshots/step_1000")
[ "$labels" = "seed 1, step 1000" ] || fail "a snapshot's label is '$labels'"

# scripts/embedding_over_training.py over a cell of two seeds: beta from the trainer's schedule
# (1e-4 at the warm-up's end, step 1000, to 0.1 at 5000), medians over the seeds per step.
cell="$tmp/cell"
for seed in 0 1; do
  run="$cell/seed$seed"
  mkdir -p "$run/snapshots/step_1000" "$run/snapshots/step_3000"
  printf 'name: c\nseed: %s\ntrain:\n  total_steps: 5000\n  beta_start: 1e-04\n  beta_end: 0.1\n  beta_anneal_steps: 0\n' \
    "$seed" >"$run/config.yaml"
  echo '{"warmup_end_step": 1000}' >"$run/summary.json"
  for step in 1000 3000; do
    within=$(awk -v s="$seed" -v t="$step" 'BEGIN { print (t == 1000 ? 0.8 : 0.2) + 0.1 * s }')
    printf '{"within_fraction": %s, "features": {"kappa": {"probe_r2": 0.5, "pc1_rank_correlation": 0.9}}}\n' \
      "$within" >"$run/snapshots/step_$step/embedding_summary.json"
  done
done
table=$(python3 "$(dirname "$0")/../scripts/embedding_over_training.py" "$cell") ||
  fail "embedding_over_training.py: $table"
echo "$table"
echo "$table" | grep -qF "| cell | 1000 | 2 | 0.0001 | 0.85 | 0.50 | 0.90 |" ||
  fail "embedding_over_training.py: wrong row for step 1000"
echo "$table" | grep -qF "| cell | 3000 | 2 | 0.0501 | 0.25 | 0.50 | 0.90 |" ||
  fail "embedding_over_training.py: wrong row for step 3000"

# A folder that is not a run folder: an error naming it, exit code 2.
mkdir -p "$tmp/not a run"
set +e
log=$("$exe" plot "$root/dr/seed1" "$tmp/not a run" --out "$tmp/none" 2>&1)
rc=$?
set -e
echo "$log"
[ "$rc" -eq 2 ] || fail "a folder without metrics.csv exited $rc, not 2"
echo "$log" | grep -qF "$tmp/not a run" || fail "the error does not name the folder"
[ ! -e "$tmp/none" ] || fail "plots were written despite the error"

# An --out that is a file, and a --groups that is a device: errors naming the option, exit 1.
touch "$tmp/a file"
set +e
log=$("$exe" plot "$root/dr/seed1" --out "$tmp/a file" 2>&1)
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "--out naming a file exited $rc, not 1"
echo "$log" | grep -qF -- "--out $tmp/a file: exists and is not a folder" ||
  fail "the error does not name --out: $log"
set +e
log=$(timeout 20 "$exe" plot --groups /dev/zero 2>&1)
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "--groups /dev/zero exited $rc, not 1"
echo "$log" | grep -qF -- "--groups /dev/zero: cannot read: not a regular file" ||
  fail "the error does not name --groups: $log"

# A run whose metrics.csv has only its header: plotted with the others, and a warning names it.
mkdir -p "$tmp/empty run"
cp "$root/dr/seed1/config.yaml" "$tmp/empty run/"
head -1 "$root/dr/seed1/metrics.csv" >"$tmp/empty run/metrics.csv"
log=$("$exe" plot "$root/dr/seed1" "$tmp/empty run" --out "$tmp/with empty" 2>&1) ||
  fail "bcpo plot with an empty run: $log"
echo "$log" | grep -qF "warning: $tmp/empty run: metrics.csv has no rows" ||
  fail "no warning for the run without rows: $log"
[ -s "$tmp/with empty/learning_curves.png" ] || fail "the other run's curve was not drawn"

echo "test_plot: ok"
