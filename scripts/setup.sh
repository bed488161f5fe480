#!/usr/bin/env bash
# Installs the Debian 12 packages penumbra builds with (only those missing), then configures
# and builds a Release tree in build/. Sourced by demo.sh and test.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

packages=(cmake ninja-build g++ libembree-dev libtbb-dev libopenexr-dev libpng-dev
          nlohmann-json3-dev libcli11-dev libgtest-dev libbenchmark-dev
          python3-matplotlib)  # the last for bench/report.py's error-against-time plots
missing=()
for p in "${packages[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "penumbra: installing ${missing[*]}" >&2
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -q
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
