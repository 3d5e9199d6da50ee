#!/usr/bin/env bash
# The device hold of 2026-12-24 (UTC night of 2026-12-23): started with setsid from the first call.
# Stage 0: scripts/gpu-check.sh of this commit (law, step parity incl. the run folder in
#   device segments on the real CudaEngine, bench).
# Stage 1: the CLI on the CUDA engine: checkpoints and frames between segments (bytes vs one
#   segment; frames vs the CPU's), a run killed (SIGKILL) and resumed on CUDA (bytes vs
#   the unbroken run), one run of the paper study through the device queue (its row vs the
#   stored study's).
# Stage 2: the whole unconfined `paper` study with Cundall's local damping
#   (`--set damping.model=local`), BDEM_GPU_BATCH=100 so that runs finish all along the
#   hold: packed where it stands, the store resumes it in a later hold.
set -u
R="$1"
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cd "$W"
B="$W/bdem"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
log "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2); $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader)"
log "commit $(cat "$R/.devbin/COMMIT")"
log "stage0 start (gpu-check)"
(cd "$R" && GPU_CHECK_SANITIZE=0 GPU_CHECK_TIMEOUT=200 BDEM_BIN=.devbin/bdem \
    GPU_BENCH_ARGS="--threads 1,16 --steps 2000 --gpu-batch 1,100,400 --gpu-steps 10000" \
    bash scripts/gpu-check.sh .devbin) >"$W/gpu-check.txt" 2>&1
log "stage0 gpu-check rc=$?"
touch "$W/stage0.done"
log "stage1 start (CLI on the CUDA engine)"
{
    S=(run --preset small --quiet --set loading.eps_max=0.05)
    $B "${S[@]}" --backend cuda --out s_whole; echo "whole rc=$?"
    $B "${S[@]}" --backend cuda --checkpoint-every 2000 --vtk-every 5000 --out s_seg; echo "segments rc=$?"
    $B "${S[@]}" --backend cpu --threads 16 --vtk-every 5000 --out s_cpu; echo "cpu rc=$?"
    for f in stress_strain.csv breaks.csv summary.json; do
        cmp s_whole/$f s_seg/$f && echo "SAME $f: cuda segments vs one segment" || echo "DIFF $f: cuda segments vs one segment"
    done
    [ -e s_seg/checkpoint.bin ] && echo "DIFF checkpoint left" || echo "SAME no checkpoint left"
    ls s_seg/vtk | sort >seg.frames; ls s_cpu/vtk | sort >cpu.frames
    cmp seg.frames cpu.frames && echo "SAME frame list ($(grep -c vtu seg.frames) frames)" || echo "DIFF frame list"
    nd=0; for f in $(grep vtu seg.frames); do cmp -s s_seg/vtk/$f s_cpu/vtk/$f || nd=$((nd+1)); done
    echo "frames differing cuda vs cpu: $nd"
    $B "${S[@]}" --backend cuda --checkpoint-every 1000 --out s_kill &
    pid=$!
    for k in $(seq 1 600); do [ -e s_kill/checkpoint.bin ] && break; sleep 0.05; done
    sleep 1.5; kill -9 $pid; wait $pid 2>/dev/null
    echo "killed; checkpoint: $(ls -la s_kill/checkpoint.bin 2>&1)"
    $B run --quiet --backend cuda --resume s_kill; echo "resume rc=$?"
    for f in stress_strain.csv breaks.csv summary.json; do
        cmp s_whole/$f s_kill/$f && echo "SAME $f: killed+resumed on cuda vs unbroken" || echo "DIFF $f: killed+resumed vs unbroken"
    done
    grep '"backend"' s_whole/summary.json
    grep -n resumed s_kill/summary.json
    $B study run paper --backend cuda --quiet --realizations 1 --subset d_crit=0.01 --subset k_t=0.1 --subset mu=0 --out one
    echo "study one rc=$?"
    python3 - "$R/docs/study/full-size/unconfined/results.csv" one/results.csv <<'PY'
import csv, sys
a = {r["run_id"]: r for r in csv.DictReader(open(sys.argv[1]))}
for r in csv.DictReader(open(sys.argv[2])):
    s = a[r["run_id"]]
    diff = [k for k in r if k not in ("wall_s", "backend") and r[k] != s.get(k)]
    print(("SAME" if not diff else "DIFF"), r["run_id"], "vs stored full-size row; differing:", diff, "backend", r["backend"])
PY
} >"$W/stage1.txt" 2>&1
log "stage1 end"
touch "$W/stage1.done"
log "stage2 start (local damping, whole study, BDEM_GPU_BATCH=100)"
BDEM_GPU_BATCH=100 "$B" study run paper --backend cuda --quiet --set damping.model=local --out local >"$W/local.log" 2>&1
log "stage2 end rc=$? $("$B" study status local --counts)"
touch "$W/stage2.done"
