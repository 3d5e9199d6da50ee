#!/usr/bin/env bash
# A device hold prepared on 2026-12-24 and NOT run (three starts failed that session): the
# next session's hold. Started with setsid from the first call:
#   mkdir -p /tmp/hold && setsid nohup bash docs/device/2026-12-24b/hold.sh "$PWD" \
#     >/tmp/hold/hold.out 2>&1 </dev/null & sleep 15; bash docs/device/2026-12-24b/poll.sh 5
# with carry [".devbin"] (binaries of a clean tree: scripts/devbin.sh); then poll.sh 25
# alone in each call, within 30 s of the last, and `poll.sh 20 pack` last.
# Stage 0: scripts/gpu-check.sh of this commit, with OUT unset (its logs stay in the tree).
# Stage 1 (GPU): the `paper` study at full size under Cundall's local damping
#   (`--set damping.model=local`): first the mu = 0.1 slice (100 runs, Fig. 3a/3b), then
#   the whole study in the same folder (the store resumes: run ids do not depend on the
#   subset), BDEM_GPU_BATCH=100 so that runs finish all along the hold.
# Stage 1' (CPU, beside it): the calibration example at the paper's size
#   (docs/calibrate/paper-size.toml, 4000 particles) on 12 of the 16 cores (issue 30;
#   needs the early stop's seating guard, measure::seated, in the binary carried).
set -u
R="$1"
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cp "$R/docs/calibrate/paper-size.toml" "$W/paper-size.toml"
cd "$W"
B="$W/bdem"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
log "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2); $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader)"
log "commit $(cat "$R/.devbin/COMMIT")"
log "stage0 start (gpu-check)"
(cd "$R" && env -u OUT GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=200 BDEM_BIN=.devbin/bdem \
    GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
    bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
log "stage0 gpu-check rc=$?"
touch "$W/stage0.done"
( s=$(date +%s); "$B" calibrate paper-size.toml --threads 12 --out cal-paper >cal-paper.out 2>cal-paper.err
  log "calibrate paper-size rc=$? wall $(( $(date +%s) - s )) s" ) &
log "stage1 start (local damping, mu = 0.1 slice, then the whole study)"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --subset mu=0.1 --out local >"$W/local-slice.log" 2>&1
log "stage1 slice end rc=$? $("$B" study status local --counts)"
touch "$W/stage1.done"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --out local >"$W/local.log" 2>&1
log "stage1 whole end rc=$? $("$B" study status local --counts)"
touch "$W/stage2.done"
wait
