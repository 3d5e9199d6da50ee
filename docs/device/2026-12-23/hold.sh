#!/usr/bin/env bash
# The device hold of 2026-12-23: started with setsid from the first call.
# Stage 0: scripts/gpu-check.sh of this commit (gpu_step_parity now holds the local-damping
#   parity on the device); then the fused step's benchmark beside it (BDEM_GPU_PAIR_PASS=0).
# Stage 1: the whole unconfined `paper` study from nothing, with the defaults (pair pass
#   without twin stores, batches of 100), timed: the 10-minute target of issue 33; every run
#   now records the bottom wall (the quasi-static indicator) and Fig. 2 has eps = 0.1.
# Beside stage 1, at nice 19 (the study's CPU preparation keeps ~98 % of the cores it asks
#   for): the paper study at 1000 particles, 2 realizations, on the CPU, confined then
#   unconfined (issue 27 item 7).
set -u
R="$1"
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cd "$W"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
log "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
log "stage0 start (gpu-check)"
(cd "$R" && GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=200 BDEM_BIN=.devbin/bdem \
    GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
    bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
log "stage0 gpu-check rc=$?"
A="--threads 1 --steps 2000 --gpu-batch 100,400 --gpu-steps 10000"
for pp in 0 1; do
    echo "== BDEM_GPU_PAIR_PASS=$pp bdem bench $A" >>"$W/bench-side-by-side.txt"
    BDEM_GPU_PAIR_PASS=$pp timeout 150 "$W/bdem" bench $A 2>&1 | grep -v '^\[' >>"$W/bench-side-by-side.txt"
    echo "== rc=${PIPESTATUS[0]}" >>"$W/bench-side-by-side.txt"
done
log "stage0 end"
touch "$W/stage0.done"
(
    export BDEM_STUDY_CHECKPOINT_S=300
    log "cpu confined start"
    nice -n 19 "$W/bdem" study run paper --particles 1000 --realizations 2 --set loading.confinement=confined \
        --backend cpu --threads 16 --quiet --out cpu1000-confined >"$W/cpu1000-confined.log" 2>&1
    log "cpu confined end rc=$? $("$W/bdem" study status cpu1000-confined --counts)"
    log "cpu unconfined start"
    nice -n 19 "$W/bdem" study run paper --particles 1000 --realizations 2 \
        --backend cpu --threads 16 --quiet --out cpu1000-unconfined >"$W/cpu1000-unconfined.log" 2>&1
    log "cpu unconfined end rc=$? $("$W/bdem" study status cpu1000-unconfined --counts)"
    touch "$W/cpu.done"
) &
log "stage1 start (whole unconfined study, defaults)"
"$W/bdem" study run paper --backend cuda --quiet --out unconfined >"$W/unconfined.log" 2>&1
log "stage1 end rc=$? $("$W/bdem" study status unconfined --counts)"
touch "$W/stage1.done"
wait
