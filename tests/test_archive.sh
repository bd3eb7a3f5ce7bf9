#!/usr/bin/env bash
# scripts/archive-runs.sh on a real grid of two tiny SAC runs with snapshots: the copy keeps every
# result file (the snapshots' evaluations included) and no weights, `bcpo report` reads it as it
# reads the runs, an unfinished run is named and skipped, and the copy put back in place of the
# grid's folder counts as done (the grid runs nothing). Also: bad arguments exit non-zero.
# Usage: test_archive.sh BCPO_EXE SOURCE_DIR
set -euo pipefail
exe=$1
src_dir=$2
archive="$src_dir/scripts/archive-runs.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

out="$tmp/grid out"
cat >"$tmp/g.yaml" <<EOF
name: keep
out: $out
configs: [$src_dir/configs/cartpole_sac.yaml]
seeds: [0, 1]
overrides:
  train.total_steps: 600
  train.warmup_steps: 200
  train.eval_every: 300
  train.eval_episodes: 1
  train.eval_grid_episodes: 1
  train.checkpoint_every: 300
  train.snapshot_every: 300
  agent.actor_hidden: [32, 32]
  agent.critic_hidden: [32, 32]
launcher: {name: local, jobs: 2}
EOF
"$exe" grid "$tmp/g.yaml" >"$tmp/grid.log" 2>&1 || fail "the grid failed: $(cat "$tmp/grid.log")"
run0="$out/cartpole_sac/seed0"
[[ -f $run0/summary.json && -f $run0/snapshots/step_300/agent.state ]] ||
  fail "the grid's run has no summary or snapshot"
"$exe" eval "$run0" --snapshot 300 --episodes 1 >/dev/null 2>&1 || fail "eval --snapshot failed"
[[ -f $run0/snapshots/step_300/eval.csv ]] || fail "eval --snapshot wrote no eval.csv"

# An unfinished run beside them (a run folder that has metrics but no summary yet).
mkdir -p "$out/cartpole_sac/seed9"
cp "$run0/metrics.csv" "$run0/config.yaml" "$out/cartpole_sac/seed9/"

kept="$tmp/kept"
log=$(bash "$archive" "$out" "$kept" 2>&1) || fail "archive-runs failed: $log"
grep -q "kept 2 finished run(s)" <<<"$log" || fail "wrong count: $log"
grep -q "not finished, not kept: cartpole_sac/seed9" <<<"$log" || fail "unfinished not named: $log"
[[ ! -e $kept/cartpole_sac/seed9 ]] || fail "the unfinished run was kept"

for f in grid.json cartpole_sac/seed0/summary.json cartpole_sac/seed0/metrics.csv \
  cartpole_sac/seed0/eval.csv cartpole_sac/seed0/eval_summary.json cartpole_sac/seed0/config.yaml \
  cartpole_sac/seed0/model/config.yaml cartpole_sac/seed0/snapshots/step_300/eval.csv \
  cartpole_sac/seed0/snapshots/step_600/config.yaml cartpole_sac/seed1/summary.json; do
  [[ -f $kept/$f ]] || fail "$f not kept"
  cmp -s "$out/$f" "$kept/$f" || fail "$f differs from the run's"
done
weights=$(find "$kept" -type f ! -name '*.csv' ! -name '*.json' ! -name '*.yaml' ! -name train.log)
[[ -z $weights ]] || fail "weights or state kept: $weights"
[[ -n $(find "$out" -name 'agent.state') ]] || fail "the source had no weights to leave out"

# bcpo report reads the copy as it reads the runs, with the runs moved away (grid.json names
# the folders where they were written; the copy stands alone, as on another machine).
"$exe" report "$out" --no-figures >"$tmp/report.log" 2>&1 || fail "report of the runs: $(cat "$tmp/report.log")"
mv "$out" "$out.away"
"$exe" report "$kept" --no-figures >"$tmp/report.log" 2>&1 || fail "report of the copy: $(cat "$tmp/report.log")"
grep -q "pending" "$kept/report.md" && fail "the copy's report has pending runs: $(cat "$kept/report.md")"
cmp -s "$out.away/report.csv" "$kept/report.csv" ||
  fail "report differs: $(diff "$out.away/report.csv" "$kept/report.csv")"
status=$("$exe" grid status "$kept" 2>&1) || true
grep -q "2 done" <<<"$status" || fail "grid status of the copy: $status"
mv "$out.away" "$out"
rm "$kept/report.csv" "$kept/report.md"

# A second archive replaces the runs in place (no stale files left from the first).
echo stale >"$kept/cartpole_sac/seed0/stale.csv"
bash "$archive" "$out" "$kept" >/dev/null 2>&1 || fail "a second archive failed"
[[ ! -e $kept/cartpole_sac/seed0/stale.csv ]] || fail "the second archive kept a stale file"

# Put back as the grid's folder, the runs are done: the grid runs nothing and touches nothing.
rm -rf "$out"
cp -rp "$kept" "$out"
before=$(stat -c %Y "$out/cartpole_sac/seed0/summary.json")
rerun=$("$exe" grid "$tmp/g.yaml" 2>&1) || fail "the grid over the copy failed: $rerun"
grep -q "2 runs, 2 done, 0 to run" <<<"$rerun" || fail "the copy's runs are not done: $rerun"
[[ $(stat -c %Y "$out/cartpole_sac/seed0/summary.json") == "$before" ]] || fail "a run was redone"

# Bad arguments.
if bash "$archive" "$tmp/none" "$tmp/x" 2>"$tmp/err"; then fail "a missing folder passed"; fi
grep -q "not a folder" "$tmp/err" || fail "no message for a missing folder: $(cat "$tmp/err")"
if bash "$archive" "$out" 2>/dev/null; then fail "one argument passed"; fi
mkdir -p "$tmp/empty"
if bash "$archive" "$tmp/empty" "$tmp/y" 2>"$tmp/err"; then fail "an empty folder passed"; fi
grep -q "no finished run" "$tmp/err" || fail "no message for an empty folder"
echo "archive-runs: all checks passed"
