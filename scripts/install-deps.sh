#!/usr/bin/env bash
# Installs bomhe's dependencies from Debian 12's archive (docs/dependencies.md says why each is
# there). Does nothing when they are already installed.
#   scripts/install-deps.sh command   what the library and the `bomhe` command need (scripts/demo.sh)
#   scripts/install-deps.sh [all]     also the tests, benchmarks, sanitizers, fuzzers, the Python
#                                     module and its test references, and MPI
set -euo pipefail
group=${1:-all}
command_packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev coinor-libipopt-dev libsuitesparse-dev libnlopt-cxx-dev
  nlohmann-json3-dev libcli11-dev gnuplot-nox
  libslicot-dev gfortran libhdf5-dev zlib1g-dev
)
all_packages=(
  "${command_packages[@]}"
  libgtest-dev libgmock-dev libbenchmark-dev libmatio-dev valgrind
  clang libclang-rt-14-dev clang-format
  python3-dev python3-pybind11 python3-numpy python3-pytest python3-matplotlib
  python3-scipy python3-statsmodels python3-sklearn python3-h5py
  libopenmpi-dev openmpi-bin
)
case "$group" in
  command) packages=("${command_packages[@]}") ;;
  all) packages=("${all_packages[@]}") ;;
  *) echo "usage: $0 [command|all]" >&2; exit 2 ;;
esac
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
