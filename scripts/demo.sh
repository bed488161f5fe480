#!/usr/bin/env bash
# Builds penumbra and renders the bundled demo scene to out/demo.exr and out/demo.png.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
mkdir -p out
./build/penumbra render scenes/demo.json -o out/demo.exr --png out/demo.png --stats out/demo-stats.json "$@"
echo "penumbra: wrote out/demo.exr, out/demo.png and out/demo-stats.json"
