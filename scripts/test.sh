#!/usr/bin/env bash
# Quick start, step 2: build everything (warnings are errors) and run the
# whole test suite through CTest (with what the browser test needs).
set -euo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
bash scripts/install-deps.sh
bash scripts/install-test-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCAUSTICA_WERROR=ON >/dev/null
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)"
