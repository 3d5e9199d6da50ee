#!/usr/bin/env bash
# Shared pieces of a device hold (docs/device/<date>/hold.sh and poll.sh source this file):
# the hold's folder W=/tmp/hold, its time-stamped log, the machine and commit lines, the
# gpu-check stage, and the poll's wait for the next stage marker (W/*.done). The holds
# of 2026-12-15 to 2026-12-24b have their own copies of these lines (records of what ran).
W=/tmp/hold

# hold_log MESSAGE...: one line "HH:MM:SS UNIX_S MESSAGE" appended to W/log.
hold_log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }

# hold_begin R: makes W, copies the carried bdem there (W/bdem), logs the machine and the
# carried binaries' commit.
hold_begin() {
    mkdir -p "$W"
    cp "$1/.devbin/bdem" "$W/bdem"
    hold_log "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2); $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader 2>&1)"
    hold_log "commit $(cat "$1/.devbin/COMMIT")"
}

# hold_gpu_check R: stage 0, scripts/gpu-check.sh of the tree R on its .devbin binaries
# (OUT unset: its logs stay in the tree), into W/gpu-check.txt; then W/stage0.done.
hold_gpu_check() {
    hold_log "stage0 start (gpu-check)"
    (cd "$1" && env -u OUT GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=200 BDEM_BIN=.devbin/bdem \
        GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
        bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
    hold_log "stage0 gpu-check rc=$?"
    touch "$W/stage0.done"
}

# hold_wait MAX_S: waits up to MAX_S s for one more stage marker, then prints the log and
# gpu-check's summary.
hold_wait() {
    local start n0
    start=$(date +%s)
    n0=$(ls "$W"/*.done 2>/dev/null | wc -l)
    while (($(date +%s) - start < $1)); do
        (($(ls "$W"/*.done 2>/dev/null | wc -l) > n0)) && break
        sleep 2
    done
    cat "$W/log"
    [[ -f "$W/gpu-check.txt" ]] && { echo "== gpu-check"; sed -n '/== summary/,$p' "$W/gpu-check.txt" | head -12; }
    return 0
}
