#!/usr/bin/env bash
# A short BCPO run on the native CartPole, stopped by SIGTERM after its first checkpoint and
# resumed, its TensorBoard log read by the standard-library reader (check_event_files.py): CRCs,
# the file-version record, steps increasing per tag (no step twice across the resume), every
# metrics.csv cell in the log. Then the log is cut mid-record, as a killed run leaves it: the
# reader names the cut. Usage: run_and_check.sh BCPO_EXE SOURCE_DIR
set -euo pipefail
exe=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python=/usr/bin/python3
[ -x "$python" ] || python=python3
run="$tmp/run"
args=(train "$src/configs/cartpole_sac.yaml" encoder.name=kl encoder.hidden=[32,32]
  train.encoder_batch_size=32 train.encoder_pretrain_steps=20 train.encoder_updates=5
  agent.actor_hidden=[32,32] agent.critic_hidden=[32,32] train.warmup_steps=300
  train.batch_size=64 train.eval_every=1000 train.eval_episodes=2 train.eval_grid_episodes=1
  train.total_steps=6000 train.checkpoint_every=500 --quiet --out "$run")
"$exe" "${args[@]}" >"$tmp/log" 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  [ -f "$run/checkpoint.bcpo" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.05
done
kill -TERM "$pid" 2>/dev/null || true
wait "$pid" || true
if [ -f "$run/summary.json" ] && grep -q '"interrupted": false' "$run/summary.json"; then
  echo "note: the run finished before SIGTERM; the resume below extends nothing" >&2
fi
"$exe" train --resume "$run" --quiet >>"$tmp/log" 2>&1 || { cat "$tmp/log" >&2; exit 1; }
"$python" "$src/tests/tensorboard/check_event_files.py" "$run"

file=$(ls "$run"/tb/events.out.tfevents.*)
size=$(stat -c %s "$file")
truncate -s $((size - 3)) "$file"
if "$python" "$src/tests/tensorboard/check_event_files.py" "$run" 2>"$tmp/err"; then
  echo "FAIL: a cut file read as whole" >&2
  exit 1
fi
grep -q "cut short" "$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
"$exe" tb "$run" | grep -q "read up to" || { echo "FAIL: bcpo tb did not name the cut" >&2; exit 1; }
echo "run_and_check: ok"
