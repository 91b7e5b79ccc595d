#!/usr/bin/env bash
# Installs the Debian 12 packages aislib needs, only those missing. Safe to run twice.
set -euo pipefail

packages=(
  cmake g++ make ninja-build ccache pkg-config git
  libtorch-dev python3-torch libopenblas0-pthread
  libyaml-cpp-dev libspdlog-dev libfmt-dev catch2 pybind11-dev
  nlohmann-json3-dev libcli11-dev libgloo-dev
  python3-numpy python3-pytest python3-dev
  python3-venv python3-wheel python3-setuptools   # docs/python.md's venv + pip routes (and their test)
  python3-optuna python3-sqlalchemy python3-sklearn python3-yaml   # ais tune: study storage, fANOVA importances (docs/tuning.md)
  python3-matplotlib python3-nbclient python3-nbformat python3-ipykernel
  clang libfuzzer-14-dev blender
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
