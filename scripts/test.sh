#!/usr/bin/env bash
# Builds and runs the test suite (README command 2; CI runs this). Long learning checks carry the
# ctest label `slow` and are left out here: run them with `ctest --test-dir build -L slow`. The
# slurm launcher's test (label `slurm`) runs here, on a private single-node Slurm it starts.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-"$root/build"}
# Slurm and munge for the slurm launcher's test (label `slurm`: it starts its own cluster).
bash "$root/scripts/install-deps.sh" --slurm
# Which machine ran the tests: the kernel's results (and Eigen's) depend on the instruction set.
echo "test machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores, AVX-512F: $(grep -qw avx512f /proc/cpuinfo && echo yes || echo no)"
bash "$root/scripts/build.sh"
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" -LE slow "$@"
