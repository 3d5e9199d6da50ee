#!/usr/bin/env bash
# The device hold of 2026-12-25 (issue 42, the diametral test), started with setsid from
# the first call:
#   mkdir -p /tmp/hold && setsid nohup bash docs/device/2026-12-25/hold.sh "$PWD" \
#     >/tmp/hold/hold.out 2>&1 </dev/null & sleep 15; bash docs/device/2026-12-25/poll.sh 5
# with carry [".devbin"] (scripts/devbin.sh); then poll.sh 25 alone in each call, within
# 30 s of the last, and `poll.sh 20 pack` last.
# Stage 0: scripts/gpu-check.sh of the carried binaries: the kernels' layout and NVRTC
#   compile, the law's parity, and gpu_step_parity, whose
#   diametral_test_matches_the_cpu_bit_for_bit is new (the kernels read the platen
#   stress's span as data, SampleParams::span).
# Stage 1: `bdem run --preset diametral` on the device and on the host's 16 cores; the run
#   folders' data files compared byte for byte (summary.json with its `backend` line
#   taken out, the one line that must differ).
set -u
R="$1"
source "$R/scripts/device-hold-lib.sh"
hold_begin "$R"
cd "$W"
B="$W/bdem"

hold_gpu_check "$R"
hold_log "stage1 start (diametral preset, cuda and cpu)"
"$B" run --preset diametral --backend cuda --quiet --out cuda >"$W/cuda.log" 2>&1
hold_log "stage1 cuda rc=$? $(tail -c 300 "$W/cuda.log" | tr '\n' ' ')"
"$B" run --preset diametral --backend cpu --threads 16 --quiet --out cpu >"$W/cpu.log" 2>&1
hold_log "stage1 cpu rc=$? $(tail -c 300 "$W/cpu.log" | tr '\n' ' ')"
for f in stress_strain.csv breaks.csv force_displacement.csv deck.toml; do
    cmp -s "cuda/$f" "cpu/$f" && hold_log "stage1 $f identical" || hold_log "stage1 $f DIFFERS"
done
grep -v '"backend"' cuda/summary.json >cuda-summary.txt
grep -v '"backend"' cpu/summary.json >cpu-summary.txt
cmp -s cuda-summary.txt cpu-summary.txt && hold_log "stage1 summary.json identical but backend" ||
    hold_log "stage1 summary.json DIFFERS: $(diff cuda-summary.txt cpu-summary.txt | head -5 | tr '\n' ' ')"
hold_log "stage1 backend: $(grep '"backend"' cuda/summary.json)"
touch "$W/stage1.done"
