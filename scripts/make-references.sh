#!/usr/bin/env bash
# Renders the reference image of every shipped scene with --preset reference
# (progressive photon mapping at every diffuse vertex, two independent halves)
# into DIR/<scene>/<scene>.exr, for `caustica converge --reference`.
#
#   bash scripts/make-references.sh [DIR] [SCENE ...]
#
# DIR defaults to refs/; SCENE defaults to all of them. The references are fixed by
# their iteration counts, not by wall time, so the same build makes the same
# images on any machine (the seed is fixed too). Times below are for 2 cores;
# docs/accuracy.md lists each reference's noise (stats.json "noise").
# CAUSTICA_BIN overrides the binary (default build/bin/caustica).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CAUSTICA_BIN:-build/bin/caustica}
out=${1:-refs}
shift || true

# scene | extra settings laid over --preset reference | about
declare -A extra=(
    [cornell-glass]="--set caustic.iterations=520"                          # 10 min
    # The bottles' ring caustics: at 250 000 photons per iteration (380
    # iterations) the reference blurred them as a progressive photon map of
    # as many photons does, and favoured it (docs/accuracy.md).
    [crystal-cabinet]="--set shoot.photons=4000000 --set caustic.iterations=190" # 14 min
    # The brilliant's spots come from a spot light that emission by power
    # gives 3 % of the photons: 250 000 per iteration blur them (measured
    # against this one: relMSE 0.00068, ten times the noise).
    [gem]="--set shoot.photons=4000000 --set caustic.iterations=64"         # 5 min
    # The tumbler's streaks too: at 250 000 photons per iteration (420
    # iterations) the reference's own radius blurred them, a caustic-layer
    # difference of 0.0003 that every render showed against it
    # (docs/planner.md, "The caustic layer's target").
    [tumbler]="--set shoot.photons=4000000 --set caustic.iterations=200"   # 10 min
    # The wine glass's and the ring's caustics are sharp lines that the
    # scenes' own configurations resolve with ~10^8 photons per estimate:
    # 4M photons per iteration (16x the preset's) keep the reference's
    # starting radius below theirs.
    [crystal-spot]="--set shoot.photons=4000000 --set caustic.iterations=200" # 10 min
    [ring-caustic]="--set shoot.photons=4000000 --set caustic.iterations=260" # 8 min
    # Spectral (dispersive glass): each photon path carries three
    # wavelengths, so the same photon counts resolve colour as well.
    [crystal-spot-lead]="--set shoot.photons=4000000 --set caustic.iterations=200" # 12 min
    # The spectrum on the card is one narrow beam's caustic: 4M photons per
    # iteration keep the first radius below the band's width.
    [prism]="--set shoot.photons=4000000 --set caustic.iterations=100"      # 6 min
    # The sun's caustic is as sharp as the spot's: 4M photons per iteration.
    [sunlit-glass]="--set shoot.photons=4000000 --set caustic.iterations=150" # 12 min
    # The drops' rosette on the ceiling and their streaks on the walls.
    [chandelier]="--set shoot.photons=4000000 --set caustic.iterations=100"
    # Motion blur: every iteration's photons are split over the shutter's 16
    # slices (docs/motion.md), so 4M per iteration keep each slice's radius.
    [turntable]="--set shoot.photons=4000000 --set caustic.iterations=100"
)
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(cornell-glass crystal-cabinet gem tumbler crystal-spot ring-caustic crystal-spot-lead prism sunlit-glass chandelier turntable)
for s in "${scenes[@]}"; do
    [ -n "${extra[$s]+x}" ] || { echo "make-references: unknown scene '$s'" >&2; exit 2; }
    echo "== $s"
    # shellcheck disable=SC2086
    "$bin" render "scenes/$s/scene.toml" --preset reference ${extra[$s]} \
        --seed 1 --out "$out/$s" --quiet
    grep -A3 '"noise"' "$out/$s/$s.stats.json" | tr -d '\n '; echo
done
