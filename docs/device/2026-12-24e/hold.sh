#!/usr/bin/env bash
# The next device hold (prepared 2026-12-24, third session), started with setsid from the
# first call:
#   mkdir -p /tmp/hold && setsid nohup bash docs/device/2026-12-24e/hold.sh "$PWD" \
#     >/tmp/hold/hold.out 2>&1 </dev/null & sleep 15; bash docs/device/2026-12-24e/poll.sh 5
# with carry [".devbin"] (binaries of a clean tree: scripts/devbin.sh); then poll.sh 25
# alone in each call, within 30 s of the last, and `poll.sh 20 pack` last.
# Stage 0: scripts/gpu-check.sh of this commit, with OUT unset: the first device runs of
#   the grid's window for far-flung particles (kernels/grid_sort.cuh, 2026-12-24;
#   gpu_step_parity's particle_thrown_far_out_of_the_grid_matches_the_cpu).
# Stage 1 (GPU): the whole `paper` study at full size under Cundall's local damping
#   (`--set damping.model=local`), through the device queue with its defaults (up to 400
#   compressions at once: the unconfined study took 1074 s so on an H100,
#   docs/device/2026-12-23b/). On 2026-12-24 its mu = 0.1 slice lost 29 of 100 runs to
#   the cell reserve, docs/device/2026-12-24d/: this run says whether the window fixes it.
set -u
R="$1"
source "$R/scripts/device-hold-lib.sh"
hold_begin "$R"
cd "$W"
B="$W/bdem"

hold_gpu_check "$R"
hold_log "stage1 start (local damping, the whole study, device queue defaults)"
"$B" study run paper --backend cuda --quiet --set damping.model=local --out local >"$W/local.log" 2>&1
hold_log "stage1 end rc=$? $("$B" study status local --counts)"
touch "$W/stage1.done"
