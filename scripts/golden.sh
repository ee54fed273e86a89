#!/usr/bin/env bash
# Golden check: proves that a change left every result byte for byte the same.
#
# It runs every shipped scene (renders off), a `compare`, an `fk` and a small
# sweep with one kresling binary, and lists the SHA-256 of every CSV and JSON
# file it wrote (all but `timing.json` and `sweep-timing.csv`, the wall-clock
# files). The list is compared with `tests/golden.sha256`, the committed one.
#
#   scripts/golden.sh [BIN]            check (exit 1 and a diff when a file changed)
#   scripts/golden.sh --update [BIN]   rewrite tests/golden.sha256
#   scripts/golden.sh --dir D [BIN]    keep the outputs in D (default: a temp dir)
#
# BIN defaults to target/release/kresling. A change that is meant to alter
# results updates the list in the same commit and says why; a refactor must
# pass it unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
update=0
dir=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --update) update=1; shift ;;
    --dir) dir="$2"; shift 2 ;;
    *) break ;;
  esac
done
bin="${1:-target/release/kresling}"
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
test -x "$bin" || { echo "golden: no binary at $bin (cargo build --release)" >&2; exit 2; }
if [[ -z "$dir" ]]; then
  dir="$(mktemp -d)"
  trap 'rm -rf "$dir"' EXIT
fi
mkdir -p "$dir"

run() { "$bin" "$@" --quiet >/dev/null; }

# Every shipped scene, with its own contact model and estimators, renders off.
# Independent, so two at a time.
ls scenes/*.toml | xargs -P 2 -I{} sh -c \
  'n=$(basename {} .toml); "$0" run {} --quiet --no-render --out "$1/run/$n" >/dev/null' \
  "$bin" "$dir"
# A second seed of an estimation scene, and the analytic model on a physics scene.
run run scenes/estimate-free.toml --seed 7 --no-render --out "$dir/seed7/estimate-free"
run run scenes/climb-elbow.toml --contact analytic --no-render --out "$dir/analytic/climb-elbow"
# compare: both contact models on one scene.
run compare scenes/climb-straight.toml --no-render --out "$dir/compare/climb-straight"
# fk: a three-section robot with backbone samples and the Jacobian.
"$bin" fk --model models/kresling-3.toml --json --jacobian --samples 5 \
  --tendons 0.040,0.050,0.045 --tendons 0.045,0.045,0.045 --tendons 0.030,0.050,0.040 \
  >"$dir/fk.json"
# A small sweep: seeds × one varied field, two jobs, no plots.
run sweep scenes/estimate-climb.toml --contact analytic --seeds 3 --estimators ekf,eskf \
  --vary truth.tendon_radius_scale=0.97..1.03:3 --jobs 2 --no-plots --out "$dir/sweep"

list="$dir/golden.sha256"
(cd "$dir" && find . -type f \( -name '*.csv' -o -name '*.json' \) \
  ! -name timing.json ! -name sweep-timing.csv ! -name golden.sha256 \
  | LC_ALL=C sort | xargs sha256sum) >"$list"
n=$(wc -l <"$list")
if [[ $update == 1 ]]; then
  cp "$list" tests/golden.sha256
  echo "golden: wrote tests/golden.sha256 ($n files)"
  exit 0
fi
if diff -u tests/golden.sha256 "$list"; then
  echo "golden: all $n files byte-identical"
else
  echo "golden: outputs differ from tests/golden.sha256 (lines above; outputs in $dir)" >&2
  trap - EXIT
  exit 1
fi
