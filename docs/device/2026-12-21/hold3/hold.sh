#!/usr/bin/env bash
# The device hold of 2026-12-21 evening (third machine): started with setsid from the first
# call. Stage 0: scripts/gpu-check.sh of this commit (the bottom-wall record joins the
# kernels); stage 1: gpu_step_parity under the two fastest tuning variants of the 18:33
# profile; stage 2: the benchmark of the baseline 645ab01 and of this commit side by side
# (default, and both variants); stage 3: the confined reading's 220 pending runs at full
# size, with the fastest variant that passed stage 1 (else the default).
set -u
R="$1"                      # the repository copy on the device
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cp "$R/.devbin/bdem-645ab01" "$W/bdem-645ab01"
cp "$R/.devbin/gpu_step_parity" "$W/gpu_step_parity"
cd "$W"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
log "stage0 start (gpu-check)"
(cd "$R" && GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=150 BDEM_BIN=.devbin/bdem \
    GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
    bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
log "stage0 end rc=$?"
touch "$W/stage0.done"
log "stage1 start (variant parity)"
ok_twin=0
for defs in "BDEM_PAIRS_TWIN=0" "BDEM_STEP_MIN_BLOCKS=5"; do
    echo "== BDEM_KERNEL_DEFINES=$defs gpu_step_parity" >>"$W/parity-variants.txt"
    BDEM_KERNEL_DEFINES="$defs" timeout 200 "$W/gpu_step_parity" --test-threads 1 >>"$W/parity-variants.txt" 2>&1
    rc=$?
    echo "== rc=$rc" >>"$W/parity-variants.txt"
    [[ $rc -eq 0 && $defs == BDEM_PAIRS_TWIN=0 ]] && ok_twin=1
done
log "stage1 end ok_twin=$ok_twin"
touch "$W/stage1.done"
log "stage2 start (bench side by side)"
A="--threads 1 --steps 2000 --gpu-batch 100,400 --gpu-steps 10000"
for run in "base|$W/bdem-645ab01|0|" "new|$W/bdem|0|" "new-pairpass-notwin|$W/bdem|1|BDEM_PAIRS_TWIN=0" \
           "new-fused-minblocks5|$W/bdem|0|BDEM_STEP_MIN_BLOCKS=5" "base-again|$W/bdem-645ab01|0|" "new-again|$W/bdem|0|"; do
    IFS='|' read -r name bin pp defs <<<"$run"
    echo "== $name: BDEM_GPU_PAIR_PASS=$pp BDEM_KERNEL_DEFINES=\"$defs\" $(basename "$bin") bench $A" >>"$W/bench-side-by-side.txt"
    BDEM_GPU_PAIR_PASS=$pp BDEM_KERNEL_DEFINES="$defs" timeout 150 "$bin" bench $A 2>&1 | grep -v '^\[' >>"$W/bench-side-by-side.txt"
    echo "== rc=${PIPESTATUS[0]}" >>"$W/bench-side-by-side.txt"
done
log "stage2 end"
touch "$W/stage2.done"
tar xzf "$R/.devstudy/confined-light.tar.gz"
touch "$W/unpacked.stamp"
log "unpacked: $("$W/bdem" study status confined --counts)"
if [[ $ok_twin -eq 1 ]]; then
    export BDEM_GPU_PAIR_PASS=1 BDEM_KERNEL_DEFINES="BDEM_PAIRS_TWIN=0"
else
    export BDEM_GPU_PAIR_PASS=0 BDEM_KERNEL_DEFINES=""
fi
export BDEM_STUDY_CHECKPOINT_S=100000
log "stage3 start (confined, BDEM_GPU_PAIR_PASS=$BDEM_GPU_PAIR_PASS BDEM_KERNEL_DEFINES=$BDEM_KERNEL_DEFINES)"
BDEM_GPU_BATCH=110 "$W/bdem" study run --out confined --backend cuda --quiet >"$W/confined.log" 2>&1
log "stage3 end rc=$? $("$W/bdem" study status confined --counts)"
touch "$W/stage3.done"
