#!/usr/bin/env bash
# Regenerate the curated example images in renders/ from the shipped scenes,
# so that they always show what a fresh run draws:
#
#   scripts/curated-renders.sh [BIN]           redraw renders/ (BIN defaults to target/release/kresling)
#   scripts/curated-renders.sh --check [BIN]   exit 1 if renders/ is not what BIN draws (CI)
#
# * climb-straight (physics): shape, pipe, tube, height, trajectory,
#   clearance, contacts, and climb.gif (drawn smaller: 240 x 336 px, every
#   36th sample, to keep the repository small);
# * compare climb-straight: compare.png;
# * estimate-climb (seed 1): orientation, estimation, rmse;
# * climb-straight-dynamic: forces, forces3d.
set -euo pipefail
cd "$(dirname "$0")/.."
check=0
if [[ "${1:-}" == "--check" ]]; then check=1; shift; fi
bin="${1:-target/release/kresling}"
test -x "$bin" || { echo "curated-renders: no binary at $bin (cargo build --release)" >&2; exit 2; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
dest=renders
if [[ $check == 1 ]]; then dest="$tmp/renders"; mkdir "$dest"; fi
# climb-straight with a small GIF: the scene plus a [render] section, in a
# copy whose robot path is absolute (the copy lives outside scenes/)
robot="$(pwd)/models/kresling-3.toml"
sed "s#^robot = \"../models/kresling-3.toml\"#robot = \"$robot\"#" scenes/climb-straight.toml > "$tmp/climb-straight.toml"
grep -q "^robot = \"$robot\"" "$tmp/climb-straight.toml" || { echo "curated-renders: climb-straight.toml's robot line changed" >&2; exit 1; }
if grep -q '^\[render\]' "$tmp/climb-straight.toml"; then
  echo "curated-renders: climb-straight.toml has its own [render] section; merge the GIF size by hand" >&2
  exit 1
fi
printf '\n[render]\ngif_width = 240\ngif_height = 336\ngif_step = 36\n' >> "$tmp/climb-straight.toml"
"$bin" run "$tmp/climb-straight.toml" --quiet --out "$tmp/straight" > /dev/null
"$bin" compare scenes/climb-straight.toml --quiet --out "$tmp/compare" > /dev/null
"$bin" run scenes/estimate-climb.toml --quiet --out "$tmp/estimate" > /dev/null
"$bin" run scenes/climb-straight-dynamic.toml --quiet --out "$tmp/dynamic" > /dev/null
for f in shape pipe tube height trajectory clearance contacts; do
  cp "$tmp/straight/renders/$f.png" "$dest/"
done
cp "$tmp/straight/renders/climb.gif" "$dest/"
cp "$tmp/compare/renders/compare.png" "$dest/"
for f in orientation estimation rmse; do
  cp "$tmp/estimate/renders/$f.png" "$dest/"
done
for f in forces forces3d; do
  cp "$tmp/dynamic/renders/$f.png" "$dest/"
done
if [[ $check == 1 ]]; then
  if ! diff -r renders "$dest" > "$tmp/diff"; then
    cat "$tmp/diff" >&2
    echo "curated-renders: renders/ is not what a fresh run draws (scripts/curated-renders.sh redraws it)" >&2
    exit 1
  fi
  echo "curated-renders: renders/ matches a fresh run ($(ls renders | wc -l) files)"
else
  echo "curated-renders: renders/ redrawn ($(ls renders | wc -l) files)"
fi
