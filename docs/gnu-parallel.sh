#!/usr/bin/env bash
# A kresling sweep split into shards with GNU parallel, on this machine or
# over ssh on several (--sshloginfile), then merged:
#
#   docs/gnu-parallel.sh scenes/estimate-climb.toml 1000 8
#
# Each shard writes its own folder; `--resume` lets a rerun of the same
# line pick up where an interrupted shard stopped. The merged sweep.csv and
# sweep.json are byte-identical to `kresling sweep` without --shard.
set -euo pipefail

SCENE=${1:-scenes/estimate-climb.toml}
SEEDS=${2:-1000}
SHARDS=${3:-8}
OUT=${OUT:-out/parallel-sweep}
KRESLING=${KRESLING:-target/release/kresling}
# extra flags, e.g. FLAGS="--vary pipe.radius=0.025..0.03:6 --contact analytic"
FLAGS=${FLAGS:-}

# one single-threaded shard per job slot, one slot per core (--jobs 100%;
# over ssh, per core of each machine)
# shellcheck disable=SC2086
parallel --jobs 100% --halt now,fail=1 --line-buffer \
    "$KRESLING" sweep "$SCENE" --seeds "$SEEDS" $FLAGS --jobs 1 \
    --shard {}/"$SHARDS" --out "$OUT/shard-{}" --resume --no-plots --quiet \
    ::: $(seq 1 "$SHARDS")

"$KRESLING" sweep-merge "$OUT"/shard-* --out "$OUT/merged"
