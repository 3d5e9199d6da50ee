#!/usr/bin/env bash
# Submits a bdem study as a Slurm job array, one shard per array task, and a merge job
# that runs when every task has ended (whether it succeeded or not):
#
#   scripts/slurm-study.sh [options] -- STUDY [--realizations R] [--subset AXIS=V,..] [--particles N] [--set K=V]
#
#   -n N          shards = array tasks (default 8)
#   -o DIR        study folder (default out/study/slurm); shard I writes DIR/shard-I,
#                 the merge writes DIR/merged (results.csv, figures/, report.md)
#   -p PARTITION  Slurm partition (default: the cluster's)
#   -t TIME       time limit per task (default 02:00:00)
#   -c CPUS       CPUs per task (default 16; passed to bdem as --threads)
#   -g            one GPU per task (--gres=gpu:1) and --backend cuda
#   -b BDEM       the bdem binary (default: $BDEM, else target/release/bdem)
#   --dry-run     write the job scripts and print the sbatch commands, submit nothing
#
# Example: scripts/slurm-study.sh -n 20 -o /scratch/paper -- paper
#          scripts/slurm-study.sh -n 4 -- paper --particles 1000 --realizations 2
#
# A task that is killed (time limit, preemption) loses only its run in progress:
# resubmitting the same command resumes every shard where it stopped (finished runs are
# skipped). `bdem study status DIR/shard-I` tells what a shard has done.
set -euo pipefail

shards=8
out="out/study/slurm"
partition=""
time_limit="02:00:00"
cpus=16
gpu=0
dry=0
bdem="${BDEM:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    -n) shards="$2"; shift 2 ;;
    -o) out="$2"; shift 2 ;;
    -p) partition="$2"; shift 2 ;;
    -t) time_limit="$2"; shift 2 ;;
    -c) cpus="$2"; shift 2 ;;
    -g) gpu=1; shift ;;
    -b) bdem="$2"; shift 2 ;;
    --dry-run) dry=1; shift ;;
    --) shift; break ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "slurm-study.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ $# -eq 0 ]; then
  echo "slurm-study.sh: give the study after --, e.g. -- paper" >&2
  exit 2
fi
case "$shards" in
  ''|*[!0-9]*) echo "slurm-study.sh: -n $shards: need an integer >= 1" >&2; exit 2 ;;
esac
if [ "$shards" -lt 1 ]; then
  echo "slurm-study.sh: -n $shards: need an integer >= 1" >&2
  exit 2
fi
if [ -z "$bdem" ]; then
  bdem="$(cd "$(dirname "$0")/.." && pwd)/target/release/bdem"
fi
if [ ! -x "$bdem" ]; then
  echo "slurm-study.sh: $bdem is not an executable (cargo build --release, or -b / \$BDEM)" >&2
  exit 2
fi
command -v sbatch >/dev/null || { echo "slurm-study.sh: sbatch not found (is this a Slurm login node?)" >&2; exit 2; }

# Refuse a bad study or bad options now, not in every task.
"$bdem" study show "$@" >/dev/null

mkdir -p "$out/slurm"
out="$(cd "$out" && pwd)"
study_args="$(printf '%q ' "$@")"
backend="--backend cpu"
gres=""
if [ "$gpu" -eq 1 ]; then
  backend="--backend cuda"
  gres="#SBATCH --gres=gpu:1"
fi
part=""
[ -n "$partition" ] && part="#SBATCH --partition=$partition"

cat > "$out/slurm/shard.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=bdem-study
#SBATCH --array=1-$shards
#SBATCH --cpus-per-task=$cpus
#SBATCH --time=$time_limit
#SBATCH --output=$out/slurm/shard-%a.log
$part
$gres
set -euo pipefail
i="\$SLURM_ARRAY_TASK_ID"
exec $(printf '%q' "$bdem") study run $study_args --out "$out/shard-\$i" --shard "\$i/$shards" --threads $cpus $backend
EOF

cat > "$out/slurm/merge.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=bdem-study-merge
#SBATCH --cpus-per-task=2
#SBATCH --time=00:30:00
#SBATCH --output=$out/slurm/merge.log
$part
set -euo pipefail
shards=()
for i in \$(seq 1 $shards); do
  [ -f "$out/shard-\$i/study.toml" ] && shards+=("$out/shard-\$i")
done
exec $(printf '%q' "$bdem") study merge "$out/merged" "\${shards[@]}"
EOF

if [ "$dry" -eq 1 ]; then
  echo "sbatch --parsable $out/slurm/shard.sbatch"
  echo "sbatch --dependency=afterany:JOBID $out/slurm/merge.sbatch"
  exit 0
fi
jobid="$(sbatch --parsable "$out/slurm/shard.sbatch")"
jobid="${jobid%%;*}"
merge="$(sbatch --parsable --dependency="afterany:$jobid" "$out/slurm/merge.sbatch")"
echo "submitted array job $jobid ($shards shards) and merge job ${merge%%;*}; results in $out/merged"
