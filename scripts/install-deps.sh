#!/usr/bin/env bash
# Installs every build, test and benchmark dependency of r2s2 from Debian 12 packages.
# Idempotent and non-interactive: packages already present are skipped by apt.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git ca-certificates
  libeigen3-dev libfftw3-dev libembree-dev libtinygltf-dev libopenexr-dev
  libtorch-dev libgloo-dev libopenblas0-pthread
  nlohmann-json3-dev libcli11-dev googletest libgtest-dev libgmock-dev
  libpng-dev zlib1g-dev
  python3 python3-numpy python3-torch
  pybind11-dev python3-dev python3-pytest python3-matplotlib
  clang libclang-rt-14-dev
  chromium
)

# Node.js runs the glTF validator (tooling only); use the machine's own node and npm when present.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all packages present"
else
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
  echo "install-deps: installed ${missing[*]}"
fi

# The scene tests' glTF validator, from the npm registry into tools/gltf-validate/node_modules.
bash "$(dirname "$0")/install-node-tools.sh"
