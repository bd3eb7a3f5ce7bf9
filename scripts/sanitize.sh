#!/usr/bin/env bash
# The unit tests under AddressSanitizer and UBSan: a second build folder (build-asan/, GCC,
# -fsanitize=address,undefined on every target, plugins included; UBSan findings abort), then
# `ctest -L unit`. Any sanitizer report fails the test it happened in; nothing of ours is
# suppressed (tests/sanitize/lsan.supp lists the third-party leaks left alone, and why).
# test_nn_allocation is not built there (it interposes malloc, as ASan does). Extra arguments
# go to ctest, e.g. scripts/sanitize.sh -R test_kl.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${SANITIZE_BUILD_DIR:-"$root/build-asan"}
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBCPO_SANITIZE=ON \
  -DBCPO_WITH_PYTHON=OFF >/dev/null  # an ASan extension module cannot load into python3
cmake --build "$build_dir" -j "$(nproc)"
# Leaks are reported at exit; abort_on_error makes a report a failing exit code.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_init_order=1
export LSAN_OPTIONS=suppressions=$root/tests/sanitize/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" -L unit "$@"
