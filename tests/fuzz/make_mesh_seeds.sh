#!/bin/sh
# Seeds for fuzz_mesh: the shipped PLY and OBJ meshes of at most
# 64 KiB, each behind its reader-choosing byte (0: PLY, 1: OBJ, 2: the PLY
# gzipped).
# Usage: tests/fuzz/make_mesh_seeds.sh OUT_DIR (from the source folder).
set -eu
out=$1
mkdir -p "$out"
find scenes -size -64k \( -name '*.ply' -o -name '*.obj' \) | while read -r f; do
  name=$(echo "$f" | tr '/' '_')
  case "$f" in
    *.ply) { printf '\000'; cat "$f"; } > "$out/$name"
           { printf '\002'; gzip -9 -n -c "$f"; } > "$out/$name.gz" ;;
    *.obj) { printf '\001'; cat "$f"; } > "$out/$name" ;;
  esac
done
