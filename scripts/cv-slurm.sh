#!/bin/bash
# Cross-validation as a Slurm array job: one fold per array task, then one merge job.
#
#   scripts/cv-slurm.sh CONFIG DATA OUT [FOLDS]
#
# submits `matmap cv --config CONFIG --data DATA --out OUT --fold $SLURM_ARRAY_TASK_ID --resume`
# for tasks 1..FOLDS (default 5) and a dependent job running `matmap cv --merge --out OUT` once
# every fold has finished (afterany: a merge of the folds that did finish is still useful).
# Re-submitting resumes: finished folds are skipped, interrupted ones continue from their last
# complete epoch. Extra sbatch options (partition, GPUs, time) come from $SBATCH_OPTS, and the
# binary from $MATMAP (default: matmap on PATH).
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,12p' "$0" >&2
  exit 2
fi
CONFIG=$1 DATA=$2 OUT=$3 FOLDS=${4:-5}
MATMAP=${MATMAP:-matmap}
mkdir -p "$OUT/slurm"
array=$(sbatch --parsable ${SBATCH_OPTS:-} --job-name=matmap-cv --array=1-"$FOLDS" \
  --output="$OUT/slurm/fold-%a.log" \
  --wrap="$MATMAP cv --config '$CONFIG' --data '$DATA' --folds $FOLDS --out '$OUT' --fold \$SLURM_ARRAY_TASK_ID --resume")
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --job-name=matmap-cv-merge --dependency=afterany:"$array" \
  --output="$OUT/slurm/merge.log" \
  --wrap="$MATMAP cv --merge --out '$OUT'")
echo "submitted folds as job $array (tasks 1-$FOLDS) and the merge as job $merge"
