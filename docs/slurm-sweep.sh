#!/usr/bin/env bash
# A kresling sweep on a Slurm cluster: one shard per array task, then a
# merge job that waits for all of them. From the repository root (after
# `cargo build --release`), on a login node:
#
#   SCENE=scenes/estimate-climb.toml SEEDS=1000 SHARDS=16 bash docs/slurm-sweep.sh
#
# Run that way (outside Slurm), the script submits itself as an array job
# of SHARDS tasks plus the merge job (afterok on the array). Each task runs
# `kresling sweep --shard K/N` into its own folder ($OUT/shard-K). The
# runs of a shard (run index mod N = K-1) do not depend on the number of
# jobs per task, so a failed or pre-empted task can be resubmitted alone
# (`sbatch --array=K docs/slurm-sweep.sh`): `--resume` skips the runs it
# had finished. The merged sweep.csv and sweep.json are byte-identical to
# a single-machine `kresling sweep` without --shard.
#
# The #SBATCH lines below are the shard tasks' defaults. sbatch flags in
# SBATCH_FLAGS are added to both submissions and override them, e.g. on a
# small test node SBATCH_FLAGS="--cpus-per-task=1 --mem=1G", or on a real
# cluster SBATCH_FLAGS="--partition=short --account=myproj --time=04:00:00"
# (the merge job keeps its own --cpus-per-task, --mem and --time). Slurm's
# own SBATCH_PARTITION, SBATCH_ACCOUNT, SBATCH_TIMELIMIT, ... work too.
#
#SBATCH --job-name=kresling-sweep
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

SCENE=${SCENE:-scenes/estimate-climb.toml}
SEEDS=${SEEDS:-1000}
SHARDS=${SHARDS:-16}
OUT=${OUT:-out/slurm-sweep}
# extra flags, e.g. FLAGS="--vary truth.tendon_radius_scale=0.95..1.05:5 --contact analytic"
FLAGS=${FLAGS:-}
KRESLING=${KRESLING:-target/release/kresling}
# extra sbatch flags for the array and the merge (see above)
SBATCH_FLAGS=${SBATCH_FLAGS:-}
export SCENE SEEDS SHARDS OUT FLAGS KRESLING SBATCH_FLAGS

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    # submit the array and the merge
    # shellcheck disable=SC2086  # SBATCH_FLAGS is a list of flags
    array=$(sbatch --parsable --export=ALL $SBATCH_FLAGS --array="1-$SHARDS" "$0")
    # shellcheck disable=SC2086
    sbatch $SBATCH_FLAGS --dependency="afterok:${array%%;*}" --export=ALL \
        --job-name=kresling-sweep-merge --cpus-per-task=1 --mem=2G --time=00:30:00 \
        --output="slurm-${array%%;*}-merge.out" \
        --wrap="$KRESLING sweep-merge $OUT/shard-* --out $OUT/merged"
    echo "submitted array job $array ($SHARDS shards) and its merge into $OUT/merged"
    exit 0
fi

K=$SLURM_ARRAY_TASK_ID
# shellcheck disable=SC2086  # FLAGS is a list of flags
"$KRESLING" sweep "$SCENE" --seeds "$SEEDS" $FLAGS \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "$K/$SHARDS" \
    --out "$OUT/shard-$K" --resume --no-plots --quiet
