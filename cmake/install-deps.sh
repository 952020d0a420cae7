#!/usr/bin/env bash
# Installs what dpa needs from Debian's archive (and nothing else): a C++20 compiler, CMake, Ninja,
# and the packages of ARCHITECTURE.md's dependency table. Idempotent: installed packages are skipped.
# Works as root or through sudo.
set -euo pipefail

packages=(
  g++ cmake ninja-build          # toolchain (CMake 3.25 on Debian 12)
  libomp-dev                     # OpenMP for clang builds (g++ brings libgomp)
  libeigen3-dev                  # Eigen 3.4: the library
  libfmt-dev                     # fmt 9: the library
  libnanoflann-dev               # nanoflann 1.4: neighbour queries in learn/
  catch2                         # Catch2 2.13: tests
  libbenchmark-dev               # Google Benchmark 1.7: benchmarks
  libcli11-dev                   # CLI11 2.1: example programs
  libsvm-dev                     # libsvm 3.24: the oracle in tests and benchmarks only
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "install-deps: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi

echo "install-deps: installing from Debian's archive: ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
