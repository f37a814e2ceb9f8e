#!/bin/bash
# One part of a Weld render, as a task of a Slurm job array: task K of N renders the K-th
# of N contiguous ranges of the -i budget (`--part auto` reads SLURM_ARRAY_TASK_ID,
# SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT) and writes OUT_DIR/part-K.exr with its
# state OUT_DIR/part-K.exr.state, checkpointed every minute: a task that is preempted or
# requeued (`--requeue`) resumes from its checkpoint.
#
# Submitted by ./submit (which sets the array size and the variables below):
#   WELD       path of the weld binary            [default: weld on PATH]
#   OUT_DIR    shared directory for parts          [default: $PWD/weld-parts]
#   WELD_ARGS  the render's options (scene, -a, -r, -i N, ...), the same for every part
#SBATCH --job-name=weld-part
#SBATCH --output=weld-part-%A_%a.log
#SBATCH --requeue
#SBATCH --signal=B:TERM@60
set -euo pipefail
WELD=${WELD:-weld}
OUT_DIR=${OUT_DIR:-$PWD/weld-parts}
K=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
OUT="$OUT_DIR/part-$K.exr"
mkdir -p "$OUT_DIR"
RESUME=()
if [ -f "$OUT.state" ]; then
    RESUME=(--resume "$OUT.state")
fi
# shellcheck disable=SC2086 # WELD_ARGS is a list of options.
exec "$WELD" render $WELD_ARGS --part auto --threads "${SLURM_CPUS_PER_TASK:-$(nproc)}" \
    --checkpoint "$OUT.state" --checkpoint-every 60 "${RESUME[@]}" -o "$OUT"
