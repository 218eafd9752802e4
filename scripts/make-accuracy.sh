#!/usr/bin/env bash
# Regenerates the convergence charts of docs/accuracy.md: `caustica converge`
# for every shipped scene against its reference, then copies each scene's
# CSV, charts and summary to docs/accuracy/<scene>.{csv,png,caustic.png,md}.
#
#   bash scripts/make-accuracy.sh [REFS] [SCENE ...]
#
# REFS (default refs/) holds the references of scripts/make-references.sh;
# cornell-glass is measured against ../shared/refs/cornell-glass-pbrt.exr, the
# independent pbrt-v4 reference, when it is there, and the same renders again
# against REFS's (converge --from; docs/accuracy/cornell-glass.own.*). Run it on
# a quiet machine: the budgets are wall time. About 55 minutes on 2 cores.
# The renders use seeds from 101 on: a reference made with seed 1 (and 2 for
# its second half) shares its random numbers with renders of those seeds,
# which would make their errors look smaller than they are.
# CAUSTICA_BIN overrides the binary (default build/bin/caustica).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CAUSTICA_BIN:-build/bin/caustica}
refs=${1:-refs}
shift || true
# CAUSTICA_ACCURACY_WORK keeps converge's folders (with every render, --keep)
# there instead of in a temporary folder removed at the end.
if [ -n "${CAUSTICA_ACCURACY_WORK:-}" ]; then
    work=$CAUSTICA_ACCURACY_WORK
    mkdir -p "$work"
else
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
fi

# scene -> converge options (besides --reference). Every scene: the planner
# (`default`, the scene's passes.toml with its "auto" keys) at 5, 15, 60 and
# 240 s, each render's balanced rounds as a curve of their own (--rounds),
# and the configuration the scene was hand-tuned with before the planner
# (scenes/NAME/hand-tuned.toml), in the same run.
both="--methods default,scenes/%s/hand-tuned.toml --times 5,15,60,240 --rounds"
declare -A opts=(
    [cornell-glass]="--region 250,344,308,368 --mask-emitters 20"
    [crystal-cabinet]="--caustic-layer caustic"
    [gem]="--caustic-layer caustic"
    [tumbler]="--caustic-layer caustic"
    [crystal-spot]="--caustic-layer caustic"
    [ring-caustic]="--caustic-layer caustic"
    [crystal-spot-lead]="--caustic-layer caustic"
    [prism]="--caustic-layer caustic"
    [sunlit-glass]="--caustic-layer caustic --mask-emitters 500"
    [chandelier]="--caustic-layer caustic"
    [turntable]="--caustic-layer caustic"
)
# The dispersive scenes' charts compare the caustic estimators themselves
# (issue 14): photon map, illumination maps, progressive photon mapping and
# path tracing, each as the planner completes it, at 5, 15 and 60 s.
estimators="--methods photonmap,illummap,progressive,pathtraced --times 5,15,60"
declare -A recipe=(
    [gem]="--methods default,photonmap,illummap,progressive,pathtraced --times 5,15,60"
    [prism]="$estimators"
    # The sun's and the sky's caustic: the planner against each estimator
    # and path tracing alone (no hand-tuned configuration: the scene came
    # after the planner).
    [sunlit-glass]="--methods default,photonmap,illummap,pathtraced --times 5,15,60"
    # The turning tumbler (motion blur; no hand-tuned configuration either).
    [turntable]="--methods default,photonmap,illummap,pathtraced --times 5,15,60"
)
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(cornell-glass crystal-cabinet gem tumbler crystal-spot ring-caustic crystal-spot-lead prism sunlit-glass chandelier turntable)
mkdir -p docs/accuracy
for s in "${scenes[@]}"; do
    [ -n "${opts[$s]+x}" ] || { echo "make-accuracy: unknown scene '$s'" >&2; exit 2; }
    ref="$refs/$s/$s.exr"
    if [ "$s" = cornell-glass ] && [ -f ../shared/refs/cornell-glass-pbrt.exr ]; then
        ref=../shared/refs/cornell-glass-pbrt.exr
    fi
    [ -f "$ref" ] || { echo "make-accuracy: no reference $ref (bash scripts/make-references.sh)" >&2; exit 2; }
    echo "== $s against $ref"
    own="$refs/$s/$s.exr"
    if [ "$ref" != "$own" ]; then
        # The pbrt-v4 reference: its figures at 60 s on the charts, and every
        # render kept to be measured against the project's own reference.
        # shellcheck disable=SC2086
        "$bin" converge "scenes/$s/scene.toml" --reference "$ref" ${both//%s/$s} ${opts[$s]} \
            --seed 101 --baseline docs/accuracy/pbrt-$s.csv --keep --out "$work/$s"
    else
        methods=${recipe[$s]:-${both//%s/$s}}
        # shellcheck disable=SC2086
        "$bin" converge "scenes/$s/scene.toml" --reference "$ref" $methods ${opts[$s]} \
            --seed 101 --keep --out "$work/$s"
    fi
    cp "$work/$s/convergence.csv" "docs/accuracy/$s.csv"
    cp "$work/$s/convergence.png" "docs/accuracy/$s.png"
    cp "$work/$s/convergence_caustic.png" "docs/accuracy/$s.caustic.png"
    cp "$work/$s/convergence.md" "docs/accuracy/$s.md"
    if [ "$ref" != "$own" ] && [ -f "$own" ]; then
        echo "== $s again against $own"
        "$bin" converge "scenes/$s/scene.toml" --reference "$own" --from "$work/$s" \
            --region 250,344,308,368 --mask-emitters 20 --out "$work/$s-own"
        cp "$work/$s-own/convergence.csv" "docs/accuracy/$s.own.csv"
        cp "$work/$s-own/convergence.png" "docs/accuracy/$s.own.png"
        cp "$work/$s-own/convergence_caustic.png" "docs/accuracy/$s.own.caustic.png"
        cp "$work/$s-own/convergence.md" "docs/accuracy/$s.own.md"
    fi
done
