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
# A task that is killed (scancel, time limit, preemption) loses only its run in progress
# (back to its last checkpoint, BDEM_STUDY_CHECKPOINT_S). The merge job runs anyway, says
# which shards are incomplete and exits 3. Resubmitting the same command (-t, -c, -p, -g
# may change; the study, its options and -n may not) submits only the shards with runs
# pending, each resuming where it stopped, and the merge again. It refuses while a job of
# the folder's last submission is still queued or running. `bdem study status DIR/shard-I`
# tells what a shard has done; logs: DIR/slurm/shard-I.log (appended), DIR/slurm/merge.log.
set -euo pipefail

shards=8
out="out/study/slurm"
partition=""
time_limit="02:00:00"
cpus=16
gpu=0
dry=0
bdem="${BDEM:-}"
command_line="$(printf '%q ' "$0" "$@")"
while [ $# -gt 0 ]; do
  case "$1" in
    -n|-o|-p|-t|-c|-b) [ $# -ge 2 ] || { echo "slurm-study.sh: $1 needs a value (see --help)" >&2; exit 2; } ;;
  esac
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
    -h|--help) sed -n '2,27p' "$0"; exit 0 ;;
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
case "$cpus" in
  ''|*[!0-9]*|0) echo "slurm-study.sh: -c $cpus: need an integer >= 1" >&2; exit 2 ;;
esac
if [ -z "$bdem" ]; then
  bdem="$(cd "$(dirname "$0")/.." && pwd)/target/release/bdem"
fi
if [ ! -x "$bdem" ]; then
  echo "slurm-study.sh: $bdem is not an executable (cargo build --release, or -b / \$BDEM)" >&2
  exit 2
fi
bdem="$(cd "$(dirname "$bdem")" && pwd)/$(basename "$bdem")"
command -v sbatch >/dev/null || { echo "slurm-study.sh: sbatch not found (is this a Slurm login node?)" >&2; exit 2; }

# Refuse a bad study or bad options now, not in every task.
"$bdem" study show "$@" >/dev/null

mkdir -p "$out/slurm"
out="$(cd "$out" && pwd)"
study_args="$(printf '%q ' "$@")"
q_bdem="$(printf '%q' "$bdem")"
q_out="$(printf '%q' "$out")"

# A folder holds one study in one shard count: a resubmission must name the same.
if [ -f "$out/slurm/study" ]; then
  was="$(cat "$out/slurm/study")"
  now="$(printf 'shards=%s\nstudy=%s\n' "$shards" "$study_args")"
  if [ "$was" != "$now" ]; then
    echo "slurm-study.sh: $out was submitted as" >&2
    sed 's/^/  /' "$out/slurm/study" >&2
    echo "  and this command gives shards=$shards study=$study_args" >&2
    echo "  (resubmit with the same -n and study, or give another -o)" >&2
    exit 2
  fi
fi

# Not while the last submission's jobs are queued or running (two tasks in one shard).
if [ -f "$out/slurm/jobs" ] && [ "$dry" -eq 0 ]; then
  last="$(tr -s ' ' '\n' <"$out/slurm/jobs" | grep -E '^[0-9]+$' | paste -sd, || true)"
  live=""
  [ -z "$last" ] || live="$(squeue -h -j "$last" -o '%i %T' 2>/dev/null || true)"
  if [ -n "$live" ]; then
    echo "slurm-study.sh: jobs of the last submission of $out are still queued or running:" >&2
    echo "$live" | sed 's/^/  /' >&2
    echo "  wait for them to end (squeue -j $last), or scancel ${last//,/ }, then submit again" >&2
    exit 2
  fi
fi

# The shards that still have runs to do (all of them the first time).
todo=()
done_list=()
for i in $(seq 1 "$shards"); do
  if [ -f "$out/shard-$i/study.toml" ]; then
    counts="$("$bdem" study status "$out/shard-$i" --shard "$i/$shards" --counts)" || {
      echo "slurm-study.sh: $out/shard-$i: bdem study status failed (see above)" >&2
      exit 2
    }
    read -r _ _ _ pending <<<"$counts"
    if [ "$pending" -eq 0 ]; then done_list+=("$i"); continue; fi
  fi
  todo+=("$i")
done

backend="--backend cpu"
gres=""
gpu_note=""
if [ "$gpu" -eq 1 ]; then
  backend="--backend cuda"
  gres="#SBATCH --gres=gpu:1"
  gpu_note=", CUDA_VISIBLE_DEVICES=\${CUDA_VISIBLE_DEVICES:-unset}"
fi
part=""
[ -n "$partition" ] && part="#SBATCH --partition=$partition"
array="$(IFS=,; echo "${todo[*]:-}")"
[ "${#todo[@]}" -ne "$shards" ] || array="1-$shards"

cat > "$out/slurm/shard.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=bdem-study
#SBATCH --array=$array
#SBATCH --cpus-per-task=$cpus
#SBATCH --time=$time_limit
#SBATCH --output=$out/slurm/shard-%a.log
#SBATCH --open-mode=append
$part
$gres
set -euo pipefail
i="\$SLURM_ARRAY_TASK_ID"
echo "== shard \$i of $shards: job \${SLURM_JOB_ID:-?} (array \${SLURM_ARRAY_JOB_ID:-?}) on \$(hostname) at \$(date -u +%FT%TZ)$gpu_note"
exec $q_bdem study run $study_args --out $q_out/shard-"\$i" --shard "\$i/$shards" --threads $cpus $backend
EOF

cat > "$out/slurm/merge.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=bdem-study-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=$out/slurm/merge.log
$part
# Merges every shard that has started, says which shards are incomplete and then exits 3
# (a complete study exits 0).
set -uo pipefail
echo "== merge: job \${SLURM_JOB_ID:-?} on \$(hostname) at \$(date -u +%FT%TZ)"
shards=()
incomplete=()
for i in \$(seq 1 $shards); do
  d=$q_out/shard-"\$i"
  if [ ! -f "\$d/study.toml" ]; then
    echo "shard \$i of $shards: incomplete: not started (log: $out/slurm/shard-\$i.log)"
    incomplete+=("\$i")
    continue
  fi
  shards+=("\$d")
  if ! read -r c p f pend < <($q_bdem study status "\$d" --shard "\$i/$shards" --counts); then
    echo "shard \$i of $shards: incomplete: bdem study status failed"
    incomplete+=("\$i")
  elif [ "\$pend" -gt 0 ]; then
    echo "shard \$i of $shards: incomplete: \$c of \$p runs complete, \$f failed, \$pend pending (log: $out/slurm/shard-\$i.log)"
    incomplete+=("\$i")
  else
    echo "shard \$i of $shards: complete: \$c of \$p runs, \$f failed"
  fi
done
if [ "\${#shards[@]}" -eq 0 ]; then
  echo "no shard has started: nothing to merge"
  exit 3
fi
$q_bdem study merge $q_out/merged "\${shards[@]}" || exit
if [ "\${#incomplete[@]}" -gt 0 ]; then
  echo "INCOMPLETE: shards \${incomplete[*]} of $shards have runs pending; resubmit the same command to run only those and merge again:"
  echo "  $command_line"
  exit 3
fi
echo "COMPLETE: all $shards shards merged into $out/merged"
EOF

printf 'shards=%s\nstudy=%s\n' "$shards" "$study_args" > "$out/slurm/study"
if [ "${#todo[@]}" -eq 0 ]; then
  what="every shard is complete"
else
  what="$(IFS=,; echo "${todo[*]}")"
  if [ "$shards" -eq 1 ] && [ "${#todo[@]}" -eq 1 ]; then what="1 shard"
  elif [ "${#todo[@]}" -eq "$shards" ]; then what="$shards shards"
  else what="shards $what of $shards; the others are complete"; fi
fi
if [ "$dry" -eq 1 ]; then
  [ "${#todo[@]}" -eq 0 ] || echo "sbatch --parsable $out/slurm/shard.sbatch"
  echo "sbatch --dependency=afterany:JOBID $out/slurm/merge.sbatch"
  exit 0
fi
if [ "${#todo[@]}" -eq 0 ]; then
  merge="$(sbatch --parsable "$out/slurm/merge.sbatch")"
  merge="${merge%%;*}"
  echo "- $merge" > "$out/slurm/jobs"
  echo "$what: submitted the merge job $merge alone; results in $out/merged"
  exit 0
fi
jobid="$(sbatch --parsable "$out/slurm/shard.sbatch")"
jobid="${jobid%%;*}"
echo "$jobid -" > "$out/slurm/jobs"
merge="$(sbatch --parsable --dependency="afterany:$jobid" "$out/slurm/merge.sbatch")" || {
  echo "slurm-study.sh: array job $jobid is submitted, but not the merge job (sbatch's error above);" >&2
  echo "  submit it with: sbatch --dependency=afterany:$jobid $out/slurm/merge.sbatch" >&2
  exit 1
}
merge="${merge%%;*}"
echo "$jobid $merge" > "$out/slurm/jobs"
echo "submitted array job $jobid ($what) and merge job $merge; results in $out/merged"
