#!/usr/bin/env bash
# Installs the Debian packages if needed, then configures and builds into build/ (Release).
# Idempotent: a second run rebuilds only what changed. BUILD_DIR and CMAKE_ARGS may be set.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-"$root/build"}
bash "$root/scripts/install-deps.sh"
# shellcheck disable=SC2086
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${CMAKE_ARGS:-} >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
