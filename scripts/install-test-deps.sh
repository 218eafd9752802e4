#!/usr/bin/env bash
# What the browser test of `caustica view` needs (tests/test_viewer.cpp):
# Debian's Chromium, Node.js and npm, and npm's playwright-core at the version
# tests/browser/package-lock.json pins. Idempotent. Without network the test
# skips, saying what is missing, and the rest of the suite still runs.
set -uo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
missing=()
for p in chromium nodejs npm; do
    if [ "$p" = nodejs ] && command -v node >/dev/null; then continue; fi
    if [ "$p" = npm ] && command -v npm >/dev/null; then continue; fi
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "caustica: installing ${missing[*]} (for the viewer's browser test)"
    sudo_cmd=()
    [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update -qq &&
        "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" ||
        echo "caustica: could not install ${missing[*]}; the browser test will be skipped"
fi
if command -v npm >/dev/null && [ ! -d "$top/tests/browser/node_modules/playwright-core" ]; then
    (cd "$top/tests/browser" && npm ci --no-audit --no-fund --loglevel=error) ||
        echo "caustica: npm could not install playwright-core; the browser test will be skipped"
fi
exit 0
