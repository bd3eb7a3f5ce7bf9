#!/usr/bin/env bash
# Keeps what a study's tables and figures are made from, without the weights: for every finished
# run under SRC (a folder with summary.json and model/config.yaml), its config, metrics, summaries,
# evaluations and embeddings, and those of its snapshots, copied to DEST with the same layout
# (plus a grid's grid.json). `bcpo report`, `bcpo plot` and scripts/*.py read the copy as they
# read the runs; copied back into a grid folder, its runs count as done for `bcpo grid`. Why: a
# long study spans sessions whose machines may not come back, and its weights (tens of MB a run)
# do not belong in the repository; evaluate and embed a run (and its snapshots) before keeping it.
#
# Usage: scripts/archive-runs.sh SRC DEST      (e.g. runs/grids/hopper_ablations docs/data/...)
# A run already in DEST is replaced; runs that are not finished are listed and skipped.
set -euo pipefail

if [[ $# -ne 2 ]]; then
  echo "usage: $0 SRC DEST   (copies every finished run's results, not its weights)" >&2
  exit 2
fi
src=${1%/}
dest=${2%/}
if [[ ! -d $src ]]; then
  echo "archive-runs: $src: not a folder" >&2
  exit 2
fi

# Result files: what bcpo writes as text next to a run's weights (metrics.csv, eval*.csv,
# *summary.json, embedding.csv, config.yaml, grid_run.json, train.log), from FROM into TO.
copy_results() {
  local from=$1 to=$2 f
  mkdir -p "$to"
  while IFS= read -r -d '' f; do
    cp -p "$f" "$to/"
  done < <(find "$from" -maxdepth 1 -type f \( -name '*.csv' -o -name '*.json' -o -name '*.yaml' \
    -o -name 'train.log' \) -print0)
}

# A copy is made in a fresh folder beside its place and swapped in, so that a failed copy leaves
# the old one whole; whatever stops the script removes the half-made folder.
partial=""
trap 'if [[ -n $partial ]]; then rm -rf "$partial"; fi' EXIT

copy_run() {
  local run=$1 out=$2 snap
  partial=$(mktemp -d "$(dirname "$out")/.archive.XXXXXX")
  chmod 755 "$partial" # mktemp makes it private; the copy should read like the runs
  copy_results "$run" "$partial"
  mkdir -p "$partial/model"
  cp -p "$run/model/config.yaml" "$partial/model/config.yaml"
  for snap in "$run"/snapshots/step_*/; do
    [[ -d $snap ]] && copy_results "$snap" "$partial/snapshots/$(basename "$snap")"
  done
  rm -rf "$out"
  mv "$partial" "$out"
  partial=""
}

# Every run folder (it writes metrics.csv from its first episode on) is finished, as for
# `bcpo grid`, with summary.json and model/config.yaml; snapshots are not runs.
finished=()
skipped=()
while IFS= read -r -d '' metrics; do
  run=$(dirname "$metrics")
  rel=${run#"$src"}
  rel=${rel#/}
  if [[ -f $run/summary.json && -f $run/model/config.yaml ]]; then
    finished+=("$rel")
  else
    skipped+=("${rel:-.}")
  fi
done < <(find "$src" -path '*/snapshots' -prune -o -name metrics.csv -print0 | sort -z)

if [[ ${#skipped[@]} -gt 0 ]]; then
  echo "archive-runs: not finished, not kept: ${skipped[*]}"
fi
if [[ ${#finished[@]} -eq 0 ]]; then
  echo "archive-runs: no finished run under $src (a run is finished with summary.json and" \
    "model/config.yaml)" >&2
  exit 1
fi
mkdir -p "$dest"
if [[ -f $src/grid.json ]]; then cp -p "$src/grid.json" "$dest/grid.json"; fi
for rel in "${finished[@]}"; do
  out=$dest${rel:+/$rel}
  mkdir -p "$(dirname "$out")"
  copy_run "$src${rel:+/$rel}" "$out"
done
echo "archive-runs: kept ${#finished[@]} finished run(s) of $src in $dest ($(du -sh "$dest" | cut -f1))"
