#!/usr/bin/env bash
# Strong scaling of a study over the GPUs of one host (issue 8): the same study with
# `--gpus 0`, `--gpus 0,1`, `--gpus 0,1,2,3` (and 0..7 where there are 8), each into its
# own folder, timed; then a check that every folder's results.csv holds the same numbers
# (all columns but wall_s and backend) and a table: GPUs, wall time, speed-up, efficiency
# (speed-up / GPUs; the issue's target is >= 0.9).
#
# Usage (on the GPU host, from the repository root):
#   BDEM_BIN=.devbin/bdem scripts/gpu-scaling.sh "1 2 4" -- paper [study run options]
# Logs and the table go to $OUT (or out/gpu-scaling). NCCL is not used (the workers share
# nothing but the host), so no NVLink multicast is involved.
set -uo pipefail
BDEM="${BDEM_BIN:-target/release/bdem}"
OUTDIR="${OUT:-out/gpu-scaling}"
mkdir -p "$OUTDIR"
counts="$1"
shift
[[ "${1:-}" == "--" ]] && shift
work="$(mktemp -d /tmp/bdem-gpu-scaling.XXXXXX)"
have=$(nvidia-smi -L 2>/dev/null | wc -l)
echo "host: $have GPU(s)"; nvidia-smi -L 2>/dev/null | sed 's/^/   /'
declare -A wall
rc=0
for g in $counts; do
    if [[ $g -gt $have ]]; then
        echo "skip $g GPUs: the host has $have"
        continue
    fi
    list=$(seq -s, 0 $((g - 1)))
    t0=$(date +%s.%N)
    NCCL_NVLS_ENABLE=0 "$BDEM" study run "$@" --gpus "$list" --quiet --out "$work/g$g" >"$OUTDIR/g$g.log" 2>&1 || rc=1
    t1=$(date +%s.%N)
    wall[$g]=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    echo "$g GPU(s): ${wall[$g]} s ($(tail -1 "$OUTDIR/g$g.log" | cut -c1-100))"
    # The numbers of every run, without the columns that may differ (wall_s, backend).
    python3 - "$work/g$g/results.csv" >"$OUTDIR/g$g.numbers" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:
    print(",".join(f"{k}={v}" for k, v in r.items() if k not in ("wall_s", "backend")))
EOF
done
first=""
for g in $counts; do
    [[ -f "$OUTDIR/g$g.numbers" ]] || continue
    if [[ -z "$first" ]]; then
        first=$g
    elif cmp -s "$OUTDIR/g$first.numbers" "$OUTDIR/g$g.numbers"; then
        echo "results.csv with $g GPUs: the same numbers as with $first"
    else
        echo "results.csv with $g GPUs DIFFERS from $first"
        rc=1
    fi
done
{
    echo "| GPUs | wall (s) | speed-up | efficiency |"
    echo "|---|---|---|---|"
    for g in $counts; do
        [[ -n "${wall[$g]:-}" ]] || continue
        awk -v g="$g" -v w="${wall[$g]}" -v w1="${wall[${first:-1}]:-0}" \
            'BEGIN{s = (w > 0 ? w1 / w : 0); printf "| %d | %.1f | %.2f | %.2f |\n", g, w, s, s / g}'
    done
} | tee "$OUTDIR/scaling.md"
rm -rf "$work"
exit $rc
