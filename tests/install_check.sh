#!/bin/sh
# CTest `install_and_package`: `cmake --install` into a scratch prefix puts
# the binary, the chart script and the presets where the binary finds them,
# and CPack makes a .deb holding them with its library dependencies.
#   sh tests/install_check.sh BUILD_DIR
set -eu
build=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/usr" >/dev/null
test -x "$tmp/usr/bin/caustica"
"$tmp/usr/bin/caustica" --version | grep -Eq '^caustica [0-9.]+ \(commit ([0-9a-f]+(-dirty)?|unknown)\)$'
test -f "$tmp/usr/share/caustica/plot_convergence.py"
for p in preview final reference pathtraced photonmap illummap progressive spectral rgb; do
    test -f "$tmp/usr/share/caustica/presets/$p.toml"
done
cpack --config "$build/CPackConfig.cmake" -B "$tmp/pkg" >/dev/null
deb=$(ls "$tmp"/pkg/*.deb)
contents=$(dpkg-deb -c "$deb")
echo "$contents" | grep -q '\./usr/bin/caustica$'
echo "$contents" | grep -q '\./usr/share/caustica/plot_convergence.py$'
dpkg-deb -f "$deb" Depends | grep -q libembree
dpkg-deb -f "$deb" Package | grep -qx caustica
echo "install_check: installed and packaged ($(basename "$deb"))"
