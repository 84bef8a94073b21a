#!/bin/bash
# The README's Slurm array job ("On a cluster"), as tests/cluster/run.sh submits it: four
# shards of one study into one directory. run.sh passes RIDESWEEP_BIN, STUDY, OUT and
# ROWS_PER_PART in the environment (sbatch exports the submitting shell's environment).
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --job-name=ridesweep-cluster-test
set -euo pipefail
# exec: Slurm's SIGTERM (scancel, time limit, preemption) goes straight to ridesweep.
exec "$RIDESWEEP_BIN" run "$STUDY" --out "$OUT" --shard auto --resume \
  --threads "$SLURM_CPUS_PER_TASK" --rows-per-part "$ROWS_PER_PART" --quiet
