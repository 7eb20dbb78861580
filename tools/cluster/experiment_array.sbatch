#!/usr/bin/env bash
# A palsim experiment as a Slurm job array: one array task per line (job) of the jobs file.
#
#   palsim experiment fov-sweep --out /shared/exp --jobs-file /shared/exp/jobs.txt   # on the login node
#   sbatch --array=1-$(wc -l < /shared/exp/jobs.txt) tools/cluster/experiment_array.sbatch /shared/exp/jobs.txt
#   palsim experiment fov-sweep --out /shared/exp --collect                           # when all are done
#
# Task k runs line k of the jobs file (`palsim experiment run DIR RUN_ID...`: the unfinished runs of
# one sequence, its bands decoded once; `--bands-per-job N` when writing the file makes smaller
# tasks, N runs each, for a shorter --time). A run works in a
# temporary folder and is renamed into place when complete, so a task that is killed or fails leaves
# nothing that looks finished: resubmit the tasks that failed (sacct shows them), or write a new
# jobs file (it lists only the unfinished runs) and submit that. Runs of the same sequence render it
# once: the first takes a file lock (flock) on it, the others wait, so DIR must be on a file system
# with working flock (NFSv4, Lustre, BeeGFS, GPFS do). The palsim on the nodes must be the version
# that wrote experiment.yaml (it is in that file).
#SBATCH --job-name=palsim-exp
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=palsim-exp-%A_%a.log
set -euo pipefail
jobs_file=${1:?usage: sbatch --array=1-N experiment_array.sbatch JOBS_FILE}
line=$(sed -n "${SLURM_ARRAY_TASK_ID:?not inside a Slurm array}p" "$jobs_file")
[[ -n "$line" ]] || { echo "no line ${SLURM_ARRAY_TASK_ID} in $jobs_file" >&2; exit 1; }
echo "task ${SLURM_ARRAY_TASK_ID}: $line"
# The line is palsim's own output: a binary path, the subcommand and arguments without spaces.
read -r -a argv <<< "$line"
exec "${argv[@]}"
