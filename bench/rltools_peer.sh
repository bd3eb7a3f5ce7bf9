#!/usr/bin/env bash
# Whole training runs, bcpo against RLtools (github:rl-tools/rl-tools), one thread each, on the
# same Pendulum task, alternating the two in one loop so that both see the same machine.
#
#   bench/rltools_peer.sh [--prefix DIR] [--baseline DIR] [--repeats N] [--steps N]
#                         [--shape small|paper] [--algorithms "sac td3"] [--variants "ofast o3"]
#                         [--concurrent] [--keep-blas-env]
#
# --prefix   an installed bcpo (cmake --install build --prefix DIR); default: build/ here
# --baseline another installed bcpo (an earlier commit), run in the same loop: before/after
# --shape    small: actor and critics [64, 64], batch 100 (RLtools' own Pendulum examples);
#            paper: [256, 256], batch 256 (the locomotion configs' sizes)
# --variants RLtools builds to run: ofast (-Ofast, its recommended flags), o3 (-O3), each
#            through OpenBLAS; ofast_noblas, o3_noblas (RLtools' own generic CPU kernels, no
#            BLAS). Default: ofast o3 ofast_noblas. A _noblas build runs in the first repeat
#            and stays in the loop only where it beat its OpenBLAS build there (it is about 15x
#            slower on the small shapes here). The summary compares bcpo with each variant and
#            with the fastest of them (by median steps/s).
# --concurrent  run each pair at the same time, one program per core (taskset 0 and 1, the sides
#            swapped every repeat), instead of one after the other: on a VM whose speed drifts
#            within minutes, two runs at once see the same machine, so their ratio does not carry
#            the drift (a pair of 2 cores; each pair is bcpo beside one RLtools build, or beside
#            the --baseline bcpo)
# --keep-blas-env  run RLtools with this shell's OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE (by
#            default both are unset for the peer: a CORETYPE of Haswell makes OpenBLAS use its
#            Haswell kernels on any CPU, 0.55x its own best on a Zen 4 EPYC); only to reproduce
#            figures taken that way
# Environment: RLTOOLS_SRC (a clone; default /tmp/rltools), RLTOOLS_MIRROR (a git directory to
# clone it from, e.g. what the tool library's `fetch github:rl-tools/rl-tools` returns),
# PEER_WORK (builds and runs; default /tmp/bcpo_rltools_peer).
#
# Matched: SAC or TD3, two hidden ReLU layers, one update per env step after 100 (paper shapes:
# 256) uniform-random warm-up steps, a replay buffer holding every step, Adam at lr 1e-3, gamma 0.99, tau 0.005;
# SAC: learned entropy weight from 0.5 (target -|A|), log-std in [-20, 2]; TD3: policy delay 2,
# target noise 0.2 clipped at 0.5, exploration noise 0.1. RLtools multiplies through OpenBLAS
# (one thread, the kernels its CPU detection picks: each row names them, from
# openblas_get_corename()); bcpo uses its own kernel, train.threads=1. Not matched (cannot be): RLtools'
# Pendulum is float, bcpo's (the native plugin) double; RLtools' sizes are compile-time.
# Timed: RLtools' training loop (its driver's clock); bcpo's summary.json wall_seconds (the
# training loop plus the 10-episode final evaluation, a few ms). Steps/s = env steps / seconds.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
prefix="" baseline="" repeats=5 steps=20000 shape=small algorithms="sac td3"
variants="ofast o3 ofast_noblas" concurrent=false keep_blas_env=false
while [ $# -gt 0 ]; do
  case $1 in
    --prefix) prefix=$2; shift 2 ;;
    --baseline) baseline=$2; shift 2 ;;
    --repeats) repeats=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --shape) shape=$2; shift 2 ;;
    --algorithms) algorithms=$2; shift 2 ;;
    --variants) variants=$2; shift 2 ;;
    --concurrent) concurrent=true; shift ;;
    --keep-blas-env) keep_blas_env=true; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "rltools_peer: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for v in $variants; do
  case $v in
    ofast | o3 | ofast_noblas | o3_noblas) ;;
    *) echo "rltools_peer: --variants: '$v' is not one of ofast o3 ofast_noblas o3_noblas" >&2; exit 2 ;;
  esac
done
case $shape in
  small) hidden=64 batch=100 warmup=100 ;;
  paper) hidden=256 batch=256 warmup=256 ;;  # bcpo wants a first batch without repeats
  *) echo "rltools_peer: --shape must be small or paper, got '$shape'" >&2; exit 2 ;;
esac
bcpo=${prefix:+$prefix/bin/bcpo}
bcpo=${bcpo:-$root/build/bin/bcpo}
[ -x "$bcpo" ] || { echo "rltools_peer: no bcpo at $bcpo (build it, or give --prefix)" >&2; exit 2; }
if [ -n "$baseline" ] && [ ! -x "$baseline/bin/bcpo" ]; then
  echo "rltools_peer: no bcpo at $baseline/bin/bcpo (--baseline)" >&2; exit 2
fi
src=${RLTOOLS_SRC:-/tmp/rltools}
work=${PEER_WORK:-/tmp/bcpo_rltools_peer}
mkdir -p "$work/bin" "$work/runs"
say() { echo "[rltools_peer] $*" >&2; }

if [ ! -f "$src/include/rl_tools/version.h" ]; then
  [ -n "${RLTOOLS_MIRROR:-}" ] ||
    { echo "rltools_peer: no RLtools clone at $src; set RLTOOLS_SRC to one, or RLTOOLS_MIRROR to a git directory to clone" >&2; exit 2; }
  say "cloning RLtools from $RLTOOLS_MIRROR into $src"
  rm -rf "$src" && git clone -q "$RLTOOLS_MIRROR" "$src"
fi
commit=$(git -C "$src" rev-parse --short=10 HEAD 2>/dev/null || echo unknown)
# RLtools declares the cblas functions itself: linking libopenblas is all it needs.
if ! echo 'int main(){}' | g++ -x c++ - -lopenblas -o /dev/null 2>/dev/null; then
  sudo_=""; [ "$(id -u)" = 0 ] || sudo_=sudo
  say "installing libopenblas-dev"
  $sudo_ apt-get install -y -qq libopenblas-dev >/dev/null
fi

driver=$root/bench/peers/rltools_pendulum.cpp
build_peer() {  # algorithm variant -> path of the executable
  local algorithm=$1 variant=$2 flag=-O3 blas=(-DRL_TOOLS_BACKEND_ENABLE_OPENBLAS) libs=(-lopenblas)
  [ "${variant%_noblas}" = ofast ] && flag=-Ofast
  [ "${variant%_noblas}" != "$variant" ] && blas=() libs=()
  local exe=$work/bin/rltools_${algorithm}_${variant}_${hidden}x${batch}_${steps}
  local cmd=(g++ -std=c++17 "$flag" -march=native -DNDEBUG -I "$src/include" "${blas[@]}"
    "-DPEER_${algorithm^^}" "-DPEER_HIDDEN=$hidden" "-DPEER_BATCH=$batch" "-DPEER_STEPS=$steps"
    "-DPEER_WARMUP=$warmup" "$driver" -o "$exe" "${libs[@]}")
  local stamp="$commit $(sha1sum "$driver" | cut -c1-12) ${cmd[*]}"
  if [ ! -x "$exe" ] || [ "$(cat "$exe.stamp" 2>/dev/null)" != "$stamp" ]; then
    say "building ${cmd[*]}"
    "${cmd[@]}" && echo "$stamp" >"$exe.stamp"
  fi
  echo "$exe"
}
json_field() { sed -n "s/.*\"$2\": *\([-0-9.eE+]*\).*/\1/p" "$1" | head -1; }
json_text() { sed -n "s/.*\"$2\": *\"\([^\"]*\)\".*/\1/p" "$1" | head -1; }
one_thread=(env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1)
# The peer at its best: OpenBLAS picks the kernels for this CPU itself (the machine's
# OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are there for other programs and would pin older ones).
peer_env=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${one_thread[@]:1}")
$keep_blas_env && peer_env=("${one_thread[@]}")

bcpo_args() {  # algorithm
  printf '%s\n' "$root/configs/pendulum_$1.yaml" "agent.actor_hidden=[$hidden,$hidden]" \
    "agent.critic_hidden=[$hidden,$hidden]" "train.batch_size=$batch" "train.warmup_steps=$warmup" \
    train.updates_per_step=1 "train.total_steps=$steps" train.eval_every=0 \
    train.eval_grid_episodes=0 train.eval_episodes=10 "train.buffer_capacity=$((steps + 1))" \
    agent.lr=1e-3 train.threads=1
  [ "$1" = sac ] && printf '%s\n' agent.tune_alpha=true agent.alpha=0.5 agent.log_std_min=-20 \
    agent.log_std_max=2
  return 0
}

results=$work/results_${shape}.tsv
# pair: the runs a ratio compares (one repeat when sequential; one concurrent pair otherwise).
printf 'algorithm\tengine\trepeat\tpair\tsteps_per_second\tfinal_eval_return\tblas_kernels\n' >"$results"
if $concurrent; then
  [ "$(nproc)" -ge 2 ] || { echo "rltools_peer: --concurrent needs 2 cores" >&2; exit 2; }
  command -v taskset >/dev/null || { echo "rltools_peer: --concurrent needs taskset (util-linux)" >&2; exit 2; }
fi
say "peer environment: ${peer_env[*]}"
say "RLtools $commit, bcpo $("$bcpo" --version | head -1) at $bcpo; $shape shapes ([$hidden, $hidden], batch $batch), $steps steps, $repeats repeats$($concurrent && echo ', concurrent pairs')"

run_rltools() {  # variant repeat pair core... -> a results row
  local v=$1 r=$2 pair=$3 out=$work/runs/rltools_${algorithm}_${1}_$2.json
  shift 3
  "$@" "${peer_env[@]}" "${exe[$v]}" "$seed" | grep '^{' >"$out"
  printf '%s\trltools_%s\t%s\t%s\t%s\t%s\t%s\n' "$algorithm" "$v" "$r" "$pair" \
    "$(json_field "$out" steps_per_second)" "$(json_field "$out" final_eval_return)" \
    "$(json_text "$out" blas_kernels)"
}
run_bcpo() {  # engine repeat pair tag core... -> a results row
  local engine=$1 r=$2 pair=$3 tag=$4 program=$bcpo
  shift 4
  [ "$engine" = bcpo_baseline ] && program=$baseline/bin/bcpo
  local dir=$work/runs/${engine}_${algorithm}_$r$tag
  "$@" "${one_thread[@]}" "$program" train "${args[@]}" "seed=$seed" --out "$dir" --overwrite --quiet >/dev/null
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$algorithm" "$engine" "$r" "$pair" \
    "$(json_field "$dir/summary.json" steps_per_second)" \
    "$(json_field "$dir/summary.json" final_eval_return)" "bcpo's own kernels"
}
# After the first repeat: a _noblas build slower than its OpenBLAS build leaves the loop.
drop_slow_noblas() {
  local kept="" v
  for v in $loop_variants; do
    if [ "${v%_noblas}" != "$v" ] && [[ " $loop_variants " == *" ${v%_noblas} "* ]]; then
      local speed_of=$(awk -F'\t' -v a="$algorithm" 'NR > 1 && $1 == a && $3 == 1 { print $2, $5 }' "$results")
      local mine=$(echo "$speed_of" | awk -v e="rltools_$v" '$1 == e { print $2 }')
      local blas=$(echo "$speed_of" | awk -v e="rltools_${v%_noblas}" '$1 == e { print $2 }')
      if awk -v m="$mine" -v b="$blas" 'BEGIN { exit !(m < b) }'; then
        say "$algorithm: $v ran $mine steps/s against ${v%_noblas}'s $blas in repeat 1: not repeated"
        continue
      fi
    fi
    kept="$kept $v"
  done
  loop_variants=$kept
}
for algorithm in $algorithms; do
  declare -A exe=()
  loop_variants=$variants
  for v in $variants; do exe[$v]=$(build_peer "$algorithm" "$v"); done
  mapfile -t args < <(bcpo_args "$algorithm")
  for r in $(seq 1 "$repeats"); do
    seed=$((r - 1))
    if ! $concurrent; then
      for v in $loop_variants; do run_rltools "$v" "$r" "$r" | tee -a "$results" >&2; done
      [ "$r" = 1 ] && drop_slow_noblas
      for engine in bcpo ${baseline:+bcpo_baseline}; do
        run_bcpo "$engine" "$r" "$r" "" | tee -a "$results" >&2
      done
      continue
    fi
    # bcpo on one core, its partner on the other; the sides swap every repeat (the two cores of
    # a VM need not be equal).
    mine=$((r % 2)) theirs=$(((r + 1) % 2))
    for partner in $loop_variants ${baseline:+baseline}; do
      pair=$r-$partner
      if [ "$partner" = baseline ]; then
        run_bcpo bcpo_baseline "$r" "$pair" "" taskset -c "$theirs" >"$work/partner.row" &
      else
        run_rltools "$partner" "$r" "$pair" taskset -c "$theirs" >"$work/partner.row" &
      fi
      partner_pid=$!
      run_bcpo bcpo "$r" "$pair" "_$partner" taskset -c "$mine" >"$work/mine.row"
      wait "$partner_pid"
      cat "$work/partner.row" "$work/mine.row" | tee -a "$results" >&2
    done
    [ "$r" = 1 ] && drop_slow_noblas
  done
  unset exe
done

# Medians over the repeats, and the median of the per-pair ratios (each pair ran back to back, or
# at once with --concurrent).
/usr/bin/env python3 - "$results" "$shape" "$hidden" "$batch" "$steps" "$commit" <<'PY'
import csv, statistics, sys
path, shape, hidden, batch, steps, commit = sys.argv[1:]
rows = list(csv.DictReader(open(path), delimiter="\t"))
print(f"# bcpo vs RLtools {commit}, Pendulum, [{hidden}, {hidden}] batch {batch}, {steps} steps, one thread; medians over repeats ({path})")
for algorithm in dict.fromkeys(r["algorithm"] for r in rows):
    mine = [r for r in rows if r["algorithm"] == algorithm and r["engine"] == "bcpo"]
    speed = statistics.median(float(r["steps_per_second"]) for r in mine)
    ret = statistics.median(float(r["final_eval_return"]) for r in mine)
    mine_by_pair = {r["pair"]: r for r in mine}
    fastest = None
    for engine in dict.fromkeys(r["engine"] for r in rows if r["engine"] != "bcpo" and r["algorithm"] == algorithm):
        peer = [r for r in rows if r["algorithm"] == algorithm and r["engine"] == engine]
        ratios = [float(mine_by_pair[r["pair"]]["steps_per_second"]) / float(r["steps_per_second"])
                  for r in peer if r["pair"] in mine_by_pair]
        peer_speed = statistics.median(float(r["steps_per_second"]) for r in peer)
        peer_ret = statistics.median(float(r["final_eval_return"]) for r in peer)
        kernels = ", ".join(sorted({r["blas_kernels"] for r in peer}))
        ratio = statistics.median(ratios)
        print(f"{algorithm} vs {engine}: bcpo {speed:.0f} steps/s, {engine} {peer_speed:.0f}; ratio {ratio:.2f} "
              f"[{min(ratios):.2f}-{max(ratios):.2f}] over {len(ratios)} pairs (final return: bcpo {ret:.1f}, {engine} {peer_ret:.1f}; "
              f"{engine}'s BLAS kernels: {kernels})")
        if engine.startswith("rltools") and (fastest is None or peer_speed > fastest[1]):
            fastest = (engine, peer_speed, ratio)
    if fastest:
        print(f"{algorithm}: RLtools' fastest variant here is {fastest[0]} ({fastest[1]:.0f} steps/s); bcpo / it {fastest[2]:.2f}")
PY
