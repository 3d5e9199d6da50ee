#!/usr/bin/env bash
# The device hold of 2026-12-21 (second machine): started with setsid from the first call.
# Stage 1: resume the unconfined paper study (199 pending runs) from the archive of the first
# hold; stage 2: the confined mu = 0.1 slice at full size (100 runs); stage 3: ncu profile.
set -u
R="$1"                      # the repository copy on the device
W=/tmp/hold
mkdir -p "$W"
cp "$R/.devbin/bdem" "$W/bdem"
cp -r "$R/scripts" "$W/scripts"
cd "$W"
B="$W/bdem"
log() { echo "$(date -u +%H:%M:%S) $(date +%s) $*" >>"$W/log"; }
tar xzf "$R/.devstudy/paper-study-partial.tar.gz"
touch "$W/unpacked.stamp"
log "unpacked: $("$B" study status study --counts)"
export BDEM_GPU_PAIR_PASS=0 BDEM_STUDY_CHECKPOINT_S=100000
log "stage1 start"
BDEM_GPU_BATCH=100 "$B" study run --out study --backend cuda --quiet >"$W/study.log" 2>&1
log "stage1 end rc=$? $("$B" study status study --counts)"
touch "$W/stage1.done"
log "stage2 start"
BDEM_GPU_BATCH=100 "$B" study run paper --set loading.confinement=confined --subset mu=0.1 \
    --backend cuda --quiet --out confined >"$W/confined.log" 2>&1
log "stage2 end rc=$? $("$B" study status confined --counts)"
touch "$W/stage2.done"
log "stage3 start"
BDEM_BIN="$B" PROFILE_NCU_PAIR=0 PROFILE_VARIANTS="," \
    bash "$W/scripts/gpu-profile.sh" "$W/profile.txt" >"$W/profile.log" 2>&1
log "stage3 end rc=$?"
touch "$W/stage3.done"
