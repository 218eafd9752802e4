#!/usr/bin/env bash
# Renders every shipped scene with its own passes.toml for one minute
# (--time-limit 60, the quick start's budget) and copies the
# combined and caustic previews into docs/gallery/, with each render's time
# and spp in docs/gallery/renders.txt (quoted by docs/gallery.md).
# Usage: bash scripts/make-gallery.sh [SCENE...]   (default: all of scenes/)
set -euo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
bin="${CAUSTICA_BIN:-build/bin/caustica}"
[ -x "$bin" ] || { echo "make-gallery: build first (bash scripts/setup.sh)" >&2; exit 2; }
mkdir -p docs/gallery
scenes=("$@")
if [ ${#scenes[@]} -eq 0 ]; then
  for f in scenes/*/scene.toml; do scenes+=("$(basename "$(dirname "$f")")"); done
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for name in "${scenes[@]}"; do
  "$bin" render "scenes/$name/scene.toml" --out "$tmp" --time-limit 60 --quiet
  cp "$tmp/$name.combined.png" "docs/gallery/$name.png"
  cp "$tmp/$name.caustic.png" "docs/gallery/$name.caustic.png"
  /usr/bin/python3 - "$tmp/$name.stats.json" "$name" >> "$tmp/renders.txt" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
c = s['caustic']
method = (f"progressive {c['estimator']}, {c['iterations']} iterations" if c.get('progressive')
          else c['estimator'])
print(f"{sys.argv[2]}: {s['total_seconds']:.1f} s, {s['gather']['spp']} spp, "
      f"{s['photons']['emitted']} photon paths, {method}, "
      f"{s['resolution'][0]}x{s['resolution'][1]}, {s['threads']} threads")
PY
  echo "make-gallery: $(tail -n 1 "$tmp/renders.txt")"
done
# Keep the lines of the scenes not rendered this time.
if [ -f docs/gallery/renders.txt ]; then
  pattern="^($(IFS='|'; echo "${scenes[*]}")):"
  grep -v -E "$pattern" docs/gallery/renders.txt >> "$tmp/renders.txt" || true
fi
sort "$tmp/renders.txt" > docs/gallery/renders.txt
