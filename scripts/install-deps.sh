#!/usr/bin/env bash
# Installs the Debian packages the project needs. Idempotent: when every package is already
# installed it does nothing (no apt-get update, no root needed). Works as root or through sudo.
#   --slurm   also Slurm and munge, for the slurm launcher's test (scripts/test.sh passes it;
#             scripts/slurm-local.sh runs a private single-node cluster with them)
#   --fuzz    also clang and its runtimes (libFuzzer, ASan, UBSan), for scripts/fuzz.sh
set -euo pipefail
with_slurm=false
with_fuzz=false
for arg in "$@"; do
  case $arg in
    --slurm) with_slurm=true ;;
    --fuzz) with_fuzz=true ;;
    *) echo "install-deps: unknown option '$arg' (known: --slurm, --fuzz)" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libtinyxml2-dev
  libmujoco-dev
  libbullet-dev libbullet-extras-dev
  libbox2d-dev
  libboost-dev libboost-filesystem-dev
  libyaml-cpp-dev
  catch2
  libcli11-dev
  libspdlog-dev libfmt-dev
  libprotobuf-dev protobuf-compiler
  zlib1g-dev libosmesa6-dev libavcodec-dev libavformat-dev libswscale-dev
  python3 python3-dev python3-matplotlib python3-numpy python3-yaml python3-pytest pybind11-dev
)
if $with_slurm; then
  packages+=(slurm-wlm munge)
fi
if $with_fuzz; then
  packages+=(clang libclang-rt-14-dev)
fi

missing=()
for pkg in "${packages[@]}"; do
  # dpkg-query prints "install ok installed" only for a fully installed package.
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  if [ "$status" != "install ok installed" ]; then
    missing+=("$pkg")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  as_root=()
elif command -v sudo >/dev/null 2>&1; then
  as_root=(sudo)
else
  echo "install-deps: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${as_root[@]}" apt-get update -q
"${as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
