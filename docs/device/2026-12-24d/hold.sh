#!/usr/bin/env bash
# The device hold of 2026-12-24 (third session of the day), started with setsid from the
# first call:
#   mkdir -p /tmp/hold && setsid nohup bash docs/device/2026-12-24d/hold.sh "$PWD" \
#     >/tmp/hold/hold.out 2>&1 </dev/null & sleep 15; bash docs/device/2026-12-24d/poll.sh 5
# with carry [".devbin"] (binaries of a clean tree: scripts/devbin.sh); then poll.sh 25
# alone in each call, within 30 s of the last, and `poll.sh 20 pack` last.
# This session has about 1350 s of device time, less than the 24c hold needs, so:
# Stage 0: scripts/gpu-check.sh of this commit, with OUT unset (its logs stay in the tree):
#   the first device runs of the calibrate cuda = cpu row and of the seating guard.
# Stage 1 (GPU; issue 30): the twin calibration at the paper's size,
#   docs/calibrate/paper-twin.toml with --backend cuda. Its CPU run is stored in
#   docs/calibrate/paper-twin/ (met after 72 runs); where the GPU's runs equal the CPU's
#   bit for bit, the CUDA calibration takes the same batches and ends with the same answer.
# Stage 2 (GPU; issue 27's damping question): the `paper` study at full size under
#   Cundall's local damping, the mu = 0.1 slice (100 runs), BDEM_GPU_BATCH=100, in what
#   time is left (the store keeps every finished run; the pack stops it).
set -u
R="$1"
source "$R/scripts/device-hold-lib.sh"
hold_begin "$R"
cp "$R/docs/calibrate/paper-twin.toml" "$W/"
cd "$W"
B="$W/bdem"

hold_gpu_check "$R"
hold_log "stage1 start (calibrate paper-twin --backend cuda)"
"$B" calibrate paper-twin.toml --backend cuda --out cal-twin-cuda >cal-twin-cuda.out 2>cal-twin-cuda.err
hold_log "stage1 calibrate rc=$? $(head -1 cal-twin-cuda.out | cut -c1-200)"
touch "$W/stage1.done"
hold_log "stage2 start (local damping, mu = 0.1 slice)"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --subset mu=0.1 --out local >"$W/local-slice.log" 2>&1
hold_log "stage2 slice end rc=$? $("$B" study status local --counts)"
touch "$W/stage2.done"
