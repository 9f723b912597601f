#!/usr/bin/env bash
# A safeflight sweep as a Slurm job array: each array task flies one shard of the experiment
# into OUT/shard-I-of-N, using the cores Slurm gave it. Submit from the repository, after
# `cargo build --release`:
#
#   sbatch examples/slurm/sweep.sbatch                       # experiments/paper.ron, 8 shards
#   EXPERIMENT=my.ron OUT=results/my sbatch --array=0-31 examples/slurm/sweep.sbatch
#
# then merge the shards (in a dependent job, or by hand once they are done):
#
#   sbatch --dependency=afterok:<array job id> --wrap \
#       "./target/release/safeflight sweep merge results/paper --out results/paper/merged"
#
# The shard comes from SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT, so
# any --array=A-B of consecutive ids works. A task that is pre-empted or hits its time limit
# gets SIGTERM: it drops the runs in flight, writes its tables and exits 143; resubmitting (or
# --requeue) resumes it where it stopped. The table does not depend on the number of shards.
#
#SBATCH --job-name=safeflight-sweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=256M
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --output=safeflight-sweep-%A_%a.out

set -euo pipefail
EXPERIMENT="${EXPERIMENT:-experiments/paper.ron}"
OUT="${OUT:-results/paper}"
SAFEFLIGHT="${SAFEFLIGHT:-./target/release/safeflight}"

# Progress lines every minute in the job's output file; --no-wall-clock keeps the tables the
# same bytes on any node (drop it to keep the timing columns).
exec "$SAFEFLIGHT" sweep "$EXPERIMENT" --out "$OUT" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --progress-every 60 --no-wall-clock
