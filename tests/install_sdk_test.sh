#!/usr/bin/env bash
# Installs the project into a temporary prefix, builds the installed copy of
# examples/third_party_plugin (share/bcpo/examples) against the installed SDK only
# (find_package(bcpo)), and checks that the installed bcpo loads it by name.
set -euo pipefail
build_dir=$1
source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
test -x "$work/prefix/bin/bcpo"
test -f "$work/prefix/include/bcpo/plugin.hpp"
# The save()/load() checks plugin authors call from their own tests.
test -f "$work/prefix/include/bcpo/testing.hpp"
test -f "$work/prefix/lib/cmake/bcpo/bcpoConfig.cmake"
# bcpo::envs, for third-party engine backends: the tasks, models and CoordinateEnv.
test -f "$work/prefix/include/bcpo/envs/coordinate_env.hpp"
# The author's guide travels with the SDK.
test -f "$work/prefix/share/bcpo/doc/plugins.md"
find "$work/prefix" -name libbcpo_envs.a | grep -q .
ls "$work/prefix/lib/bcpo/plugins/"bcpo_uniform.so >/dev/null

# The installed bcpo finds its installed plugins with no environment variable, and not the build
# tree's.
unset BCPO_PLUGIN_PATH
listing=$("$work/prefix/bin/bcpo" plugins)
echo "$listing" | grep -q "$work/prefix/lib/bcpo/plugins/bcpo_uniform.so"
if echo "$listing" | grep -q "(build tree)"; then
  echo "installed bcpo searched the build tree" >&2
  exit 1
fi

# The installed Python package (when built) imports from the prefix and finds the installed
# plugins, not the build tree's, with no environment variable.
package=$(find "$work/prefix" -path '*dist-packages/bcpo/__init__.py' | head -1)
if [ -n "$package" ]; then
  site=$(dirname "$(dirname "$package")")
  PYTHONPATH="$site" /usr/bin/python3 -c "
import sys, bcpo
dirs = {p['library'].rsplit('/', 1)[0] for p in bcpo.plugins()}
assert dirs == {'$work/prefix/lib/bcpo/plugins'}, dirs
assert bcpo.__file__.startswith('$site'), bcpo.__file__
env = bcpo.make('cartpole', backend='native')
env.reset(seed=0)
"
fi

# The example as installed (share/bcpo/examples), built from a copy, as a user would.
test -f "$work/prefix/share/bcpo/examples/third_party_plugin/CMakeLists.txt"
cp -r "$work/prefix/share/bcpo/examples/third_party_plugin" "$work/example_src"
cmake -S "$work/example_src" -B "$work/example" \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/example" -j2 >/dev/null
plugin_dir="$work/example/plugins"
ls "$plugin_dir"/bcpo_*.so >/dev/null

export BCPO_PLUGIN_PATH="$plugin_dir"
"$work/prefix/bin/bcpo" plugins | grep -q "stratified"
cat > "$work/run.yaml" <<'YAML'
env: {backend: native, task: cartpole}
context:
  sampler: stratified
  strata: 3
YAML
"$work/prefix/bin/bcpo" config check "$work/run.yaml" | grep -q "sampler: stratified"
# The example's own tests, built against the installed SDK.
(cd "$work/example" && ctest --output-on-failure)
echo "install test passed"
