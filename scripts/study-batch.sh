#!/usr/bin/env bash
# The batch size of a device call's study shards (scripts/device-call.sh), printed as one
# line "RATE BATCH MIN_S":
#
#   scripts/study-batch.sh BENCH_LOG|- PER LEFT
#
# BENCH_LOG: the output of `bdem bench` with a CUDA table (`-`: none; the rate is then
# STUDY_RATE, default 1.75e9 particle-steps/s, the batch-100 rate of 2026-12-15); PER: runs
# per shard; LEFT: seconds left for the shards. RATE: the CUDA table's particle-steps/s
# of the largest batch no larger than PER (0 if it has none). BATCH: the largest of PER
# (when above 50), 50, 25, 10, 5 (none above PER) whose shard fits LEFT, n batches of
# b x C / RATE + 10 s each plus 20 s, with C = 4000 x 1,565,564 material particle-steps,
# one paper run; else the largest whose one batch fits (b x C / RATE + 30 <= LEFT; the
# shard goes on in a later call); else 0 (none fits). MIN_S: one batch's estimate plus 30 s,
# the least time left with which a shard is started (GPU_STUDY_MIN_S of gpu-study.sh; a
# batch cut by the deadline loses its runs); 30 when BATCH is 0.
set -euo pipefail
[[ $# -eq 3 ]] || { sed -n '2,6p' "$0" >&2; exit 2; }
log="$1" per="$2" left="$3"
[[ "$per" =~ ^[0-9]+$ && "$per" -ge 1 ]] || { echo "study-batch: PER $per: need an integer >= 1" >&2; exit 2; }
[[ "$left" =~ ^-?[0-9]+$ ]] || { echo "study-batch: LEFT $left: need an integer (seconds)" >&2; exit 2; }
if [[ "$log" == - ]]; then
    rate="${STUDY_RATE:-1.75e9}"
else
    # Rows of the CUDA table only (its first column is samples): the CPU table, whose first
    # column is threads, may follow it.
    rate=$(awk -v per="$per" '/^bdem bench --backend cuda/{g=1; next} /^bdem bench/{g=0}
        g && $1 ~ /^[0-9]+$/ && $1 <= per && $1 >= b {b=$1; r=$4} END{print r+0}' "$log")
fi
awk -v r="$rate" -v t="$left" -v per="$per" 'BEGIN{
    c = 4000 * 1565564; pick = 0; nb = 0
    if (per > 50) bs[++nb] = per
    split("50 25 10 5", d, " "); for (i = 1; i <= 4; i++) if (d[i] <= per) bs[++nb] = d[i]
    if (r > 0) for (i = 1; i <= nb; i++) { b = bs[i]
        n = int((per + b - 1) / b); if (n * (b * c / r + 10) + 20 <= t) { pick = b; break } }
    if (r > 0 && pick == 0) for (i = 1; i <= nb; i++) { b = bs[i]
        if (b * c / r + 30 <= t) { pick = b; break } }
    min_s = (pick > 0) ? int(pick * c / r + 30) : 30
    printf "%s %d %d\n", r, pick, min_s }'
