#!/usr/bin/env bash
# The main job on the embedded default config (README command 1).
# Until the BCPO trainer lands, it lists the plugins and validates the default config: CartPole
# with the paper's 3-D context, printed fully resolved.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-"$root/build"}
bash "$root/scripts/build.sh"
"$build_dir/bin/bcpo" plugins
echo
echo "# resolved default config (bcpo config check):"
"$build_dir/bin/bcpo" config check "$@"
