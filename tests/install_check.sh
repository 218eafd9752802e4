#!/bin/sh
# CTest `install_and_package`: `cmake --install` into a scratch prefix puts
# the binary, its image module, the chart script and the presets where the
# binary finds them, and CPack makes a .deb holding them with its library
# dependencies.
#   sh tests/install_check.sh BUILD_DIR
set -eu
build=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/usr" >/dev/null
test -x "$tmp/usr/bin/caustica"
"$tmp/usr/bin/caustica" --version | grep -Eq '^caustica [0-9.]+ \(commit ([0-9a-f]+(-dirty)?|unknown)\)$'
test -f "$tmp/usr/share/caustica/plot_convergence.py"
test -f "$tmp/usr/lib/caustica/libcaustica_oiio.so"
# A PNG is read through the image module, found from the installed binary.
python3 -c '
import struct, sys, zlib
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 1, 8, 2, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(b"\x00" + bytes([255, 0, 0, 0, 255, 0]))) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)' "$tmp/two.png"
"$tmp/usr/bin/caustica" compare "$tmp/two.png" "$tmp/two.png" >/dev/null
for p in preview final reference pathtraced photonmap illummap progressive spectral rgb; do
    test -f "$tmp/usr/share/caustica/presets/$p.toml"
done
cpack --config "$build/CPackConfig.cmake" -B "$tmp/pkg" >/dev/null
deb=$(ls "$tmp"/pkg/*.deb)
contents=$(dpkg-deb -c "$deb")
echo "$contents" | grep -q '\./usr/bin/caustica$'
echo "$contents" | grep -q '\./usr/share/caustica/plot_convergence.py$'
echo "$contents" | grep -q '\./usr/lib/caustica/libcaustica_oiio.so$'
dpkg-deb -f "$deb" Depends | grep -q libopenimageio
dpkg-deb -f "$deb" Depends | grep -q libembree
dpkg-deb -f "$deb" Package | grep -qx caustica
echo "install_check: installed and packaged ($(basename "$deb"))"
