#!/usr/bin/env bash
# Runs shards of a study on a GPU machine that allows one command a limited time and
# returns only a few files (the device machine of docs/performance.md): each shard is run
# with `bdem study run --backend cuda --shard I/N` into its own folder, under a deadline,
# and packed into $OUT/shard-I-of-N.tar.gz (without the per-run PNG plots and the
# checkpoints of unfinished runs, about 1 MB each at the paper size). Back on the
# Rust machine, unpack the archives and join them:
#   for f in shard-*.tar.gz; do mkdir -p "${f%.tar.gz}"; tar xzf "$f" -C "${f%.tar.gz}"; done
#   bdem study merge out/paper shard-*-of-N/
# A shard killed by the deadline keeps its finished runs (every run is stored when its
# batch ends). To go on with it in a later call (a fresh machine), carry the archive back:
# with GPU_STUDY_RESUME=DIR, a DIR/shard-I-of-N.tar.gz from an earlier call is unpacked
# into the shard's folder first, and `bdem study run` skips the runs it already holds; a
# shard whose archive there is complete is passed over (nothing run, nothing packed). The
# archives kept in git (docs/study/paper/shards/, scripts/study-collect.sh) are such a DIR.
# GPU_STUDY_MIN_S (default 30): a shard is started only with at least that many seconds
# left (device-call.sh sets it to the time of one batch, which a kill would lose).
#
# Usage: BDEM_BIN=.devbin/bdem scripts/gpu-study.sh DEADLINE_UNIX_S N I [I ...] -- [study run args]
# (GPU_STUDY_BACKEND=cpu runs the same flow on the CPU, to try it without a GPU)
#   e.g. scripts/gpu-study.sh $(( $(date +%s) + 540 )) 8 1 2 -- paper
set -uo pipefail
BDEM="${BDEM_BIN:-target/release/bdem}"
OUTDIR="${OUT:-out/gpu-study}"
mkdir -p "$OUTDIR"
deadline="$1"
n="$2"
shift 2
shards=()
while [[ $# -gt 0 && "$1" != "--" ]]; do
    shards+=("$1")
    shift
done
[[ "${1:-}" == "--" ]] && shift
work="$(mktemp -d /tmp/bdem-gpu-study.XXXXXX)"
rc=0
for i in "${shards[@]}"; do
    dir="$work/shard-$i-of-$n"
    mkdir -p "$dir"
    prev="${GPU_STUDY_RESUME:-}/shard-$i-of-$n.tar.gz"
    resumed=""
    if [[ -n "${GPU_STUDY_RESUME:-}" && -f "$prev" ]]; then
        tar xzf "$prev" -C "$dir" || { echo "gpu-study: cannot unpack $prev" >&2; rc=1; continue; }
        # complete, planned, failed, pending; none pending: nothing left to run (a failed
        # run stays failed: runs are deterministic).
        read -r nc np _ nq < <("$BDEM" study status "$dir" --shard "$i/$n" --counts 2>/dev/null)
        if [[ "${nq:-}" == 0 ]]; then
            echo "== shard $i/$n: done in $prev ($nc of $np runs complete), passed over"
            rm -rf "$dir"
            continue
        fi
        resumed="   resuming from $prev ($(find "$dir/runs" -name result.json 2>/dev/null | wc -l) runs done)"
    fi
    left=$((deadline - $(date +%s)))
    if [[ $left -lt ${GPU_STUDY_MIN_S:-30} ]]; then
        echo "gpu-study: ${left} s left, under the ${GPU_STUDY_MIN_S:-30} s a shard needs: shard $i/$n and those after it not started"
        rc=1
        break
    fi
    echo "== shard $i/$n (${left} s left)"
    [[ -n "$resumed" ]] && echo "$resumed"
    t0=$(date +%s.%N)
    timeout --signal=KILL "$left" "$BDEM" study run "$@" --backend "${GPU_STUDY_BACKEND:-cuda}" --shard "$i/$n" --out "$dir" \
        >"$OUTDIR/shard-$i-of-$n.log" 2>&1
    src=$?
    t1=$(date +%s.%N)
    awk -v a="$t0" -v b="$t1" -v s="$src" 'BEGIN{printf "   exit %d after %.1f s\n", s, b-a}'
    [[ $src -ne 0 ]] && rc=1
    tail -3 "$OUTDIR/shard-$i-of-$n.log" | sed 's/^/   /'
    tar czf "$OUTDIR/shard-$i-of-$n.tar.gz" --exclude='*.png' --exclude=checkpoint.bin -C "$dir" . &&
        ls -la "$OUTDIR/shard-$i-of-$n.tar.gz" | awk '{print "   packed " $5 " bytes"}'
done
rm -rf "$work"
exit $rc
