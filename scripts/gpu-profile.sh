#!/usr/bin/env bash
# Where the GPU step pipeline spends its time, on a device machine (docs/performance.md
# "GPU: the step pipeline"): Nsight Compute (ncu) sections of the step's kernels
# (`bdem_step` and `bdem_maintain`, then `bdem_pairs`, `bdem_gather` and `bdem_maintain`
# of the pair pass) on the benchmark's batch, then the benchmark once per setting of the
# kernels' tuning macros (BDEM_KERNEL_DEFINES, src/backend/cuda/mod.rs), everything into one
# text file. Usage (repository root, bdem built elsewhere):
#   BDEM_BIN=.devbin/bdem bash scripts/gpu-profile.sh OUTFILE
# PROFILE_BATCH (default 400) samples; PROFILE_VARIANTS: comma-separated settings of
# BDEM_KERNEL_DEFINES to time, a setting starting with `pair:` with the pair pass
# (BDEM_GPU_PAIR_PASS=1, src/backend/gpu_batch.rs) and the defines after the colon
# (default: none, i.e. the built-in values, then BDEM_STEP_MIN_BLOCKS=5, 6 and 8,
# BDEM_STEP_PREFETCH=0, and the pair pass with the built-in values, BDEM_PAIRS_TWIN=1,
# BDEM_PAIRS_MIN_BLOCKS=5 and 6), each `bdem bench --gpu-batch PROFILE_BATCH --gpu-steps PROFILE_STEPS` (default
# 4000); PROFILE_NCU=0 leaves ncu out (PROFILE_NCU_PAIR=0 only its run of the pair pass);
# PROFILE_BASE_BIN=PATH also times another build of bdem first (the baseline of a change,
# same machine); PROFILE_DECK_SETS (default packing.particle_order=morton; empty: none)
# times deck settings that change only the sample's memory order, after the BEST line.
set -uo pipefail
BDEM="${BDEM_BIN:-target/release/bdem}"
out="${1:?usage: gpu-profile.sh OUTFILE}"
B="${PROFILE_BATCH:-400}"
# One timed row of the benchmark: binary $1 on the batch of B samples, further `bdem bench`
# arguments after it (the step form and macros come from the environment).
bench_batch() {
    local bin="$1"
    shift
    timeout 120 "$bin" bench --threads 1 --steps 10 --gpu-batch "$B" --gpu-steps "${PROFILE_STEPS:-4000}" "$@"
}
: >"$out"
if [[ "${PROFILE_NCU:-1}" != 0 ]]; then
    NCU="$(command -v ncu || ls /opt/nvidia/nsight-compute/*/ncu /usr/local/cuda/bin/ncu 2>/dev/null | head -1)"
    if [[ -n "$NCU" ]]; then
        sections=""
        for x in ${PROFILE_SECTIONS:-SpeedOfLight Occupancy LaunchStats MemoryWorkloadAnalysis MemoryWorkloadAnalysis_Chart WarpStateStats SchedulerStats ComputeWorkloadAnalysis SourceCounters}; do
            sections+=" --section $x"
        done
        modes="0"
        [[ "${PROFILE_NCU_PAIR:-1}" != 0 ]] && modes="0 1"
        for pp in $modes; do
            # Launches alternate step, maintain (pairs, gather, maintain with the pair
            # pass); skip the start (setup, first rebuilds).
            echo "== ncu ($NCU), batch $B, BDEM_GPU_PAIR_PASS=$pp" >>"$out"
            BDEM_GPU_PAIR_PASS=$pp timeout "${PROFILE_NCU_TIMEOUT:-150}" "$NCU" --clock-control none \
                --kernel-name regex:'^bdem_(step|pairs|gather|maintain)$' --launch-skip "${PROFILE_SKIP:-600}" \
                --launch-count "$((${PROFILE_COUNT:-4} + 2 * pp))" \
                $sections "$BDEM" bench --threads 1 --steps 10 --gpu-batch "$B" --gpu-steps 800 >>"$out" 2>&1
            echo "ncu exit $?" >>"$out"
        done
    else
        echo "== ncu not found" >>"$out"
    fi
fi
if [[ -n "${PROFILE_BASE_BIN:-}" ]]; then
    # the same benchmark with another build (e.g. the commit before a change)
    echo "== base binary $PROFILE_BASE_BIN" >>"$out"
    bench_batch "$PROFILE_BASE_BIN" >>"$out" 2>&1
    echo "bench exit $?" >>"$out"
fi
IFS=',' read -r -a variants <<<"${PROFILE_VARIANTS:-,BDEM_STEP_MIN_BLOCKS=5,BDEM_STEP_MIN_BLOCKS=6,BDEM_STEP_MIN_BLOCKS=8,BDEM_STEP_PREFETCH=0,pair:,pair:BDEM_PAIRS_TWIN=1,pair:BDEM_PAIRS_MIN_BLOCKS=5,pair:BDEM_PAIRS_MIN_BLOCKS=6}"
for v in "${variants[@]}"; do
    pp=0
    if [[ "$v" == pair:* ]]; then
        pp=1
        v="${v#pair:}"
    fi
    echo "== BDEM_GPU_PAIR_PASS=$pp BDEM_KERNEL_DEFINES=\"$v\"" >>"$out"
    one="$(mktemp)"
    BDEM_GPU_PAIR_PASS=$pp BDEM_KERNEL_DEFINES="$v" bench_batch "$BDEM" >"$one" 2>&1
    echo "bench exit $?" >>"$one"
    cat "$one" >>"$out"
    # the GPU row of the batch: samples, particles, steps, particle-steps/s, ...
    rate=$(awk -v b="$B" '$1 == b && $4 ~ /^[0-9.]+e[+]?[0-9]+$/ {r = $4} END {printf "%.4e\n", r + 0}' "$one")
    rm -f "$one"
    [[ "$rate" != 0.0000e+00 ]] && echo "$rate $pp $v" >>"$out.rates"
done
# The fastest setting, for whoever runs next on this machine (scripts/device-call.sh runs
# the study with it: every setting gives the same bits): "BEST rate pair_pass defines".
if [[ -s "$out.rates" ]]; then
    sort -g -r "$out.rates" | head -1 | awk '{d = ""; for (k = 3; k <= NF; k++) d = d (k > 3 ? " " : "") $k; print "BEST", $1, $2, d}' >>"$out"
    rm -f "$out.rates"
fi
# Deck settings that change the sample's memory layout, not its physics (PROFILE_DECK_SETS,
# comma-separated `--set` values; default: the Morton particle order, src/protocol/order.rs),
# each with the fused step and the pair pass at their built-in macros. Not candidates for
# BEST: they renumber the particles, so the results differ by rounding (tests/particle_order.rs).
IFS=',' read -r -a decksets <<<"${PROFILE_DECK_SETS-packing.particle_order=morton}"
for d in "${decksets[@]}"; do
    [[ -z "$d" ]] && continue
    for pp in 0 1; do
        echo "== deck --set $d, BDEM_GPU_PAIR_PASS=$pp" >>"$out"
        BDEM_GPU_PAIR_PASS=$pp bench_batch "$BDEM" --set "$d" >>"$out" 2>&1
        echo "bench exit $?" >>"$out"
    done
done
grep -E '^==|^BEST|^ +[0-9]+ +[0-9]+ +[0-9.]+ +[0-9.e+]+' "$out" | tail -30
