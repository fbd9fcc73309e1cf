#!/usr/bin/env bash
# Installs, from Debian 12's packages, everything the build, the demo and the tests need.
# Idempotent: skips apt-get entirely when every package is already installed.
set -euo pipefail
pkgs=(
  build-essential cmake pkg-config python3
  libeigen3-dev libgtest-dev libbenchmark-dev
  libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  libusb-1.0-0-dev umockdev libumockdev-dev libsodium-dev zlib1g-dev
  clang libclang-rt-14-dev valgrind
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm
  gnuplot-nox chromium
  parallel slurm-wlm munge
  python3-jsonschema
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then echo "deps: need root to apt-get install" >&2; exit 1; fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
