#!/usr/bin/env bash
# The main job, end to end on vcan with embedded defaults: installs what is missing, builds
# `anglegw`, sets up vcan (natively, or inside User-Mode Linux on kernels without CAN) and runs
# the demo there.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash vcan-scripts/install-deps.sh
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake --preset release "${launcher[@]}" >/dev/null
cmake --build --preset release -j "$(nproc)" --target anglegw | grep -v '^\[' || true
exec vcan-scripts/vcan-run.sh bash vcan-scripts/demo-inside.sh "$root/build/release/bin/anglegw"
