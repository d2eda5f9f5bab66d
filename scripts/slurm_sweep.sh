#!/bin/bash
# Run a flutterlab sweep as a Slurm job array: task K of N runs `--shard K/N` (the points
# whose index % N == K), then one dependent job joins the shard tables with sweep-merge,
# which refuses a missing or doubled shard, and draws the plots.
#
#   scripts/slurm_sweep.sh sweeps/fig14_1_leading.ron 8            # 8 array tasks
#   SWEEP_OUT=/scratch/$USER/sweeps scripts/slurm_sweep.sh sweeps/fig14_6_gain.ron 4
#
# Each task gets SWEEP_CPUS cores (default 4) and runs that many rayon threads; the table of
# the merged run is byte-identical to a single-machine `flutterlab sweep` of the same file.
# Edit SBATCH_EXTRA for your site (partition, account, time limit), e.g.
#   SBATCH_EXTRA="--partition=short --account=wind --time=01:00:00"
set -euo pipefail

sweep=${1:?usage: slurm_sweep.sh SWEEP.ron N_SHARDS}
n=${2:?usage: slurm_sweep.sh SWEEP.ron N_SHARDS}
out=${SWEEP_OUT:-out/sweeps}
cpus=${SWEEP_CPUS:-4}
bin=${FLUTTERLAB:-flutterlab}
extra=${SBATCH_EXTRA:-}
# The sweep's `name:` (its tables are <name>.shard-K-of-N.csv).
name=$(sed -n 's/^ *name: *"\([^"]*\)".*/\1/p' "$sweep" | head -1)
mkdir -p "$out/shards" "$out/logs"

# shellcheck disable=SC2086
array=$(sbatch --parsable $extra \
    --job-name="sweep-$name" \
    --array="0-$((n - 1))" \
    --cpus-per-task="$cpus" \
    --output="$out/logs/$name-%a.log" \
    --wrap="$bin sweep '$sweep' --out '$out/shards' --shard \${SLURM_ARRAY_TASK_ID}/$n --threads $cpus --quiet")

# The merge runs only when every array task succeeded (afterok on the whole array).
# The shard table names are `<sweep name>.shard-K-of-N.csv` (the `name:` in the sweep file).
# shellcheck disable=SC2086
sbatch --parsable $extra \
    --job-name="merge-$name" \
    --dependency="afterok:$array" \
    --output="$out/logs/$name-merge.log" \
    --wrap="$bin sweep-merge '$sweep' '$out'/shards/$name.shard-*-of-$n.csv -o '$out/$name.csv'"
echo "submitted array $array ($n shards) and its merge"
