#!/usr/bin/env bash
# The device hold of 2026-12-23 (evening): started with setsid from the first call.
# Stage 0: scripts/gpu-check.sh of this commit (law, step parity incl. local damping, bench).
# Stage 1: the whole unconfined `paper` study from nothing with the device queue (the
#   defaults: up to 400 compressions at once, chunks of 50, segments of about 120 s),
#   timed: issue 33's 10-minute target, on an H100 if that is the card.
# Stage 2: the same study with Cundall's local damping (`--set damping.model=local`),
#   BDEM_GPU_BATCH=100 so that runs finish within the hold; packed where it stands (the
#   store resumes it in a later hold).
set -u
R="$1"
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cd "$W"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
log "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2); $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader)"
log "stage0 start (gpu-check)"
(cd "$R" && GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=200 BDEM_BIN=.devbin/bdem \
    GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
    bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
log "stage0 gpu-check rc=$?"
touch "$W/stage0.done"
log "stage1 start (whole unconfined study, device queue defaults)"
"$W/bdem" study run paper --backend cuda --quiet --out unconfined >"$W/unconfined.log" 2>&1
log "stage1 end rc=$? $("$W/bdem" study status unconfined --counts)"
touch "$W/stage1.done"
log "stage2 start (local damping, BDEM_GPU_BATCH=100)"
BDEM_GPU_BATCH=100 "$W/bdem" study run paper --backend cuda --quiet --set damping.model=local \
    --out local >"$W/local.log" 2>&1
log "stage2 end rc=$? $("$W/bdem" study status local --counts)"
touch "$W/stage2.done"
