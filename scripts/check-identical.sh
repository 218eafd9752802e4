#!/usr/bin/env bash
# Renders every shipped scene at --preset preview --seed 1 (one thread) and
# checks that each layer equals the same render of another build exactly
# (every pixel's difference zero), for refactorings that must not change a
# single sample.
#
#   bash scripts/check-identical.sh save DIR      # render with build/bin/caustica into DIR
#   bash scripts/check-identical.sh check DIR     # render again and compare with DIR
#
# CAUSTICA_BIN picks another binary; CAUSTICA_SCENES a space-separated list of
# scene.toml files (default: every scenes/*/scene.toml).
set -euo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${CAUSTICA_BIN:-$top/build/bin/caustica}"
mode="${1:?usage: check-identical.sh save|check DIR}"
dir="${2:?usage: check-identical.sh save|check DIR}"
scenes="${CAUSTICA_SCENES:-$(ls "$top"/scenes/*/scene.toml)}"
render() {  # scene out-dir
    "$bin" render "$1" --preset preview --seed 1 --threads 1 --quiet --out "$2"
}
case "$mode" in
    save)
        for s in $scenes; do render "$s" "$dir"; echo "saved $(basename "$(dirname "$s")")"; done ;;
    check)
        work="$(mktemp -d)"
        trap 'rm -rf "$work"' EXIT
        status=0
        for s in $scenes; do
            name="$(basename "$(dirname "$s")")"
            render "$s" "$work"
            # compare's mae is the mean of |A - B| over every channel of a
            # layer: zero exactly when every value is equal.
            if "$bin" compare "$work/$name.exr" "$dir/$name.exr" --json |
                python3 -c 'import json,sys
d = json.load(sys.stdin)
bad = [l["layer"] for l in d["layers"] if l["mae"] != 0.0 or l["rmse"] != 0.0]
print(" ".join(bad)); sys.exit(1 if bad else 0)' >"$work/bad.txt"; then
                echo "identical  $name ($(ls "$dir/$name".*.png | wc -l) previews)"
            else
                echo "DIFFERENT  $name: $(cat "$work/bad.txt")"
                status=1
            fi
        done
        exit $status ;;
    *) echo "usage: check-identical.sh save|check DIR" >&2; exit 2 ;;
esac
