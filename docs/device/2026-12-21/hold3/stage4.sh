#!/usr/bin/env bash
# Stage 4: the unconfined study's d_crit = 0.07 quarter (100 runs, one batch) with the pair
# pass without twin stores, to compare its split and rate with hold 2's batch of the same runs
# (default fused step) and its results with theirs.
W=/tmp/hold; cd "$W"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
export BDEM_GPU_PAIR_PASS=1 BDEM_KERNEL_DEFINES="BDEM_PAIRS_TWIN=0" BDEM_STUDY_CHECKPOINT_S=100000
log "stage4 start (unconfined d_crit=0.07, pair pass, no twin)"
BDEM_GPU_BATCH=100 "$W/bdem" study run paper --subset d_crit=0.07 --backend cuda --quiet --out unconf07 >"$W/unconf07.log" 2>&1
log "stage4 end rc=$? $("$W/bdem" study status unconf07 --counts)"
touch "$W/stage4.done"
