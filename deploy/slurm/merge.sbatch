#!/bin/bash
# Merges the parts of a Weld render (after the array, `--dependency=afterok:ARRAY`):
# OUT_DIR/part-*.exr.state -> OUTPUT (and OUTPUT.state, which can be merged again).
#   WELD     path of the weld binary     [default: weld on PATH]
#   OUT_DIR  the parts' directory        [default: $PWD/weld-parts]
#   OUTPUT   the merged image            [default: $OUT_DIR/merged.exr]
#SBATCH --job-name=weld-merge
#SBATCH --output=weld-merge-%j.log
set -euo pipefail
WELD=${WELD:-weld}
OUT_DIR=${OUT_DIR:-$PWD/weld-parts}
OUTPUT=${OUTPUT:-$OUT_DIR/merged.exr}
exec "$WELD" merge "$OUT_DIR"/part-*.exr.state -o "$OUTPUT" --state "$OUTPUT.state"
