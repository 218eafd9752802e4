#!/usr/bin/env bash
# Quick start, step 1: install what is missing, build Release, render the
# default scene to out/ (EXR, PNG previews, stats.json).
set -euo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCAUSTICA_WERROR=ON >/dev/null
cmake --build build -j"$(nproc)" --target caustica
scene="${CAUSTICA_DEFAULT_SCENE:-scenes/crystal-spot/scene.toml}"
build/bin/caustica render "$scene" --out out --time-limit 60
echo "caustica: rendered $scene into $top/out/"
