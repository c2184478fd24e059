#!/usr/bin/env bash
# Installs bomhe's build and test dependencies from Debian 12's archive (docs/dependencies.md
# says why each is there). Does nothing when they are already installed.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev coinor-libipopt-dev libsuitesparse-dev libnlopt-cxx-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev gnuplot-nox
  clang libclang-rt-14-dev clang-format
  libslicot-dev gfortran libmatio-dev libhdf5-dev zlib1g-dev valgrind
  python3-dev python3-pybind11 python3-numpy python3-scipy python3-pytest python3-matplotlib python3-h5py
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing: ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "error: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
