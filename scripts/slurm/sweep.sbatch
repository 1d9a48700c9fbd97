#!/usr/bin/env bash
# A bumpsweep sweep as a SLURM job array: copy this file, set the array and
# the time limit, submit with the sweep file and an output directory:
#
#   sbatch --array=1-16 scripts/slurm/sweep.sbatch sweeps/overnight-1m.toml results/overnight
#
# Each array task runs one shard (bumpsweep maps SLURM_ARRAY_TASK_ID through
# SLURM_ARRAY_TASK_MIN/_STEP/_COUNT: any `--array=A-B[:S]` works; for a list
# such as --array=1,5,9 pass --shard K/N yourself). Shards are contiguous
# ranges of whole configurations, each within one configuration of 1/N of
# the scenarios, and all write into the one output directory:
# DIR/summary/shard=K-of-N/part-*.parquet reads as one dataset.
#
# At the time limit SLURM sends SIGTERM (then SIGKILL after KillWait, 30 s):
# bumpsweep stops taking work within a second, keeps everything it solved as
# complete parts, marks its manifest "interrupted" and exits 75. Submit the
# same command again: `--resume` finishes each shard with nothing lost or
# duplicated (finished shards say "nothing to do"). With --requeue, a task
# that SLURM requeues itself (node failure, preemption) resumes the same way. Two tasks that land on the same shard
# cannot corrupt it: the second is refused (exit 2) by a lock on the shard.
#
#SBATCH --job-name=bumpsweep
#SBATCH --time=08:00:00
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=2G
#SBATCH --requeue
#SBATCH --output=bumpsweep-%A_%a.out

set -euo pipefail
sweep=${1:?usage: sbatch --array=... sweep.sbatch SWEEP.toml OUT_DIR}
out=${2:?usage: sbatch --array=... sweep.sbatch SWEEP.toml OUT_DIR}
# The binary: on PATH, or set BUMPSWEEP=/path/to/bumpsweep (sbatch exports the environment).
bin=${BUMPSWEEP:-bumpsweep}
exec "$bin" run "$sweep" --out "$out" --resume --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
