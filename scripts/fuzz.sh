#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang, AddressSanitizer and UBSan into build-fuzz/
# (core, envs and the registry: no engine, no plugin) and runs each for SECONDS (default 60). A crash, a
# sanitizer report, a leak, an input that takes over 10 s or 2 GiB, or an exception other than
# bcpo::Error fails the run; the input that did it is left in build-fuzz/findings/<target>/ (add
# it to tests/fuzz/corpus/<target>/ with the fix, and a regression test). The committed seeds in
# tests/fuzz/corpus/ are read, never written: what a run discovers goes to build-fuzz/corpus/.
# FUZZ_SEED (default 1) fixes libFuzzer's random seed, so that CI explores the same inputs on
# every run; set another to explore elsewhere.
#   scripts/fuzz.sh [SECONDS] [TARGET...]    targets: config override archive mjcf plugin
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${FUZZ_BUILD_DIR:-"$root/build-fuzz"}
seconds=${1:-60}
shift || true
targets=("$@")
(( ${#targets[@]} > 0 )) || targets=(config override archive mjcf plugin)
[[ $seconds =~ ^[0-9]+$ ]] || { echo "fuzz.sh: SECONDS must be a whole number, got '$seconds'" >&2; exit 2; }
bash "$root/scripts/install-deps.sh" --fuzz
CC=clang CXX=clang++ cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DBCPO_FUZZ=ON -DBCPO_BUILD_TESTS=OFF -DBCPO_WITH_MUJOCO=OFF -DBCPO_WITH_BULLET=OFF \
  -DBCPO_WITH_BOX2D=OFF >/dev/null
cmake --build "$build_dir" -j "$(nproc)" --target "${targets[@]/#/fuzz_}"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
failed=()
for target in "${targets[@]}"; do
  exe="$build_dir/tests/fuzz/fuzz_$target"
  corpus="$build_dir/corpus/$target"
  findings="$build_dir/findings/$target"
  mkdir -p "$corpus" "$findings"
  seeds=("$root/tests/fuzz/corpus/$target")
  # The MJCF reader also starts from the project's models.
  [[ $target == mjcf ]] && seeds+=("$root/envs/mujoco")
  # The plugin check starts from a real (small) ELF library with the entry symbol.
  [[ $target == plugin ]] && cp "$build_dir/tests/fuzz/libfuzz_plugin_seed.so" "$corpus/seed.so"
  if [[ $target == archive ]]; then
    # A valid archive of this build's format, so the fuzzer starts past the header checks.
    BCPO_FUZZ_WRITE_SEED="$corpus/valid.state" "$exe"
  fi
  echo "fuzz_$target: ${seconds} s"
  if ! "$exe" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$findings/" "$corpus" "${seeds[@]}" \
      >"$build_dir/fuzz_$target.log" 2>&1; then
    echo "fuzz_$target: FAILED (input in $findings/, log $build_dir/fuzz_$target.log):" >&2
    grep -E "ERROR|SUMMARY|runtime error|terminate called|Test unit written" \
      "$build_dir/fuzz_$target.log" | head -20 >&2 || true
    failed+=("$target")
    continue
  fi
  grep -E "stat::number_of_executed_units|stat::new_units_added" "$build_dir/fuzz_$target.log" |
    sed "s/^/  /"
done
if (( ${#failed[@]} > 0 )); then
  echo "fuzz.sh: ${#failed[@]} target(s) failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: ${#targets[@]} target(s), ${seconds} s each, no finding"
