#!/usr/bin/env bash
# The device hold of 2026-12-24 (second session of the day), started with setsid from the
# first call:
#   mkdir -p /tmp/hold && setsid nohup bash docs/device/2026-12-24c/hold.sh "$PWD" \
#     >/tmp/hold/hold.out 2>&1 </dev/null & sleep 15; bash docs/device/2026-12-24c/poll.sh 5
# with carry [".devbin"] (binaries of a clean tree: scripts/devbin.sh); then poll.sh 25
# alone in each call, within 30 s of the last, and `poll.sh 20 pack` last.
# Stage 0: scripts/gpu-check.sh of this commit, with OUT unset (its logs stay in the tree);
#   also the first device check of the early stop's seating guard in kernels/reduce.cuh.
# Stage 1 (GPU): the `paper` study at full size under Cundall's local damping
#   (`--set damping.model=local`): first the mu = 0.1 slice (100 runs, Fig. 3a/3b), then
#   the whole study in the same folder (the store resumes: run ids do not depend on the
#   subset), BDEM_GPU_BATCH=100 so that runs finish all along the hold (issue 27's damping).
# Stage 1' (CPU, beside it, 7 + 7 of the 16 cores; issue 30): the two calibrations at the
#   paper's size (4000 particles): docs/calibrate/paper-twin.toml (a twin experiment: the
#   targets are bdem's own mean at a chosen point) and docs/calibrate/paper-size.toml (the
#   1000-particle example's targets, which may lie out of reach at this size).
set -u
R="$1"
source "$R/scripts/device-hold-lib.sh"
hold_begin "$R"
cp "$R/docs/calibrate/paper-size.toml" "$R/docs/calibrate/paper-twin.toml" "$W/"
cd "$W"
B="$W/bdem"

hold_gpu_check "$R"
for c in twin size; do
    ( s=$(date +%s); "$B" calibrate "paper-$c.toml" --threads 7 --out "cal-$c" >"cal-$c.out" 2>"cal-$c.err"
      hold_log "calibrate paper-$c rc=$? wall $(( $(date +%s) - s )) s" ) &
done
hold_log "stage1 start (local damping, mu = 0.1 slice, then the whole study)"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --subset mu=0.1 --out local >"$W/local-slice.log" 2>&1
hold_log "stage1 slice end rc=$? $("$B" study status local --counts)"
touch "$W/stage1.done"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --out local >"$W/local.log" 2>&1
hold_log "stage1 whole end rc=$? $("$B" study status local --counts)"
touch "$W/stage2.done"
wait
