#!/usr/bin/env bash
# One call on the device machine (docs/performance.md "GPU: the step pipeline"): the GPU
# check (tests, determinism repeat, benchmark) and, if it passes and STUDY_SHARDS is set,
# shards of the paper study under a deadline (scripts/gpu-study.sh), everything packed
# into at most a few files under $OUT. Build here first and strip into .devbin/ with
# `bash scripts/devbin.sh` (cargo build and test --no-run, then strip), then run (with
# carry [".devbin"]):
#   STUDY_SHARDS="1 2" bash scripts/device-call.sh      # BDEM_GPU_BATCH=N to fix the batch
# DEADLINE (s after the start, default 560) bounds the whole call; GPU_CHECK_SANITIZE=0 leaves
# out the compute-sanitizer rows of the check (about a minute); GPU_CHECK_FULL=1 adds the
# paper preset's GPU-vs-CPU run as the check's last row (about 4 minutes); GPU_PROFILE=1
# profiles the kernels after the check (scripts/gpu-profile.sh, $OUT/profile.txt), and the
# study shards then run with the fastest setting it timed (STUDY_FASTEST=0: the built-in
# one). Each row is also
# printed as a `ROW` line into $OUT/check.txt as it ends, so a call cut short keeps them. To go on with shards an
# earlier call left unfinished, put its shard-I-of-N.tar.gz files in .devstudy/ (ignored by
# git), carry it too (carry [".devbin", ".devstudy"]) and set GPU_STUDY_RESUME=.devstudy;
# or keep the archives in git (scripts/study-collect.sh puts them in docs/study/paper/shards,
# which travels with the tree) and call with GPU_STUDY_RESUME=docs/study/paper/shards
# STUDY_SHARDS=auto: every shard not yet done there, in order, while time is left.
# A later call of the same session, after a call whose check of this very binary passed,
# may give the study the whole call: GPU_CHECK=0 (no check; the batch size from the
# benchmark output STUDY_BENCH of that call, e.g. docs/device/<date>/bench.txt, else from
# STUDY_RATE, particle-steps/s) and STUDY_N=4 STUDY_SHARDS=3 (one shard of 100 runs in one
# batch of 100, about 390 s at the 2026-12-15 rate of a batch of 100; larger batches run
# faster).
set -uo pipefail
OUT="${OUT:-out/device-call}"
mkdir -p "$OUT"
T0=$(date +%s)
nvidia-smi -L
logs="$(mktemp -d /tmp/bdem-gpu-check-logs.XXXXXX)"
if [[ "${GPU_CHECK:-1}" == 0 ]]; then
    # Only for a later call of a session whose earlier call checked this very binary.
    echo "check skipped (GPU_CHECK=0): the study's batch size from ${STUDY_BENCH:-STUDY_RATE}"
    rc=0
else
    OUT="$logs" GPU_CHECK_TIMEOUT="${GPU_CHECK_TIMEOUT:-120}" BDEM_BIN="${BDEM_BIN:-.devbin/bdem}" \
        GPU_BENCH_ARGS="${GPU_BENCH_ARGS:---threads 1,16 --steps 5000 --gpu-batch 1,50,100,400 --gpu-steps 10000}" \
        bash scripts/gpu-check.sh .devbin >"$OUT/check.txt" 2>&1
    rc=$?
    tar czf "$OUT/gpu-check-logs.tar.gz" -C "$logs" .
    # the benchmark alone too: docs/device/<date>/bench.txt, STUDY_BENCH of later calls
    [[ -f "$logs/gpu-check/bench.log" ]] && cp "$logs/gpu-check/bench.log" "$OUT/bench.txt"
    tail -60 "$OUT/check.txt"
    echo "check rc=$rc after $(($(date +%s) - T0)) s"
fi
if [[ $rc -eq 0 && "${GPU_PROFILE:-0}" == 1 ]]; then
    # ncu sections and the tuning-macro variants of the benchmark (scripts/gpu-profile.sh)
    BDEM_BIN="${BDEM_BIN:-.devbin/bdem}" bash scripts/gpu-profile.sh "$OUT/profile.txt"
    echo "profile done after $(($(date +%s) - T0)) s"
fi
if [[ $rc -eq 0 && -n "${STUDY_SHARDS:-}" ]]; then
    # The paper's 400 runs in STUDY_N shards (default 8: 50 runs each; 4: 100 each, whose
    # one batch of 100 runs faster than two of 50 but needs a call of its own).
    # BDEM_GPU_BATCH=auto (the default): the batch of scripts/study-batch.sh, from the rate
    # the check's benchmark measured (it times 1, 50, 100 and 400 samples) for the largest
    # batch up to the shard's size (when the check was skipped: of STUDY_BENCH, else
    # STUDY_RATE, default 1.75e9, the batch-100 rate of 2026-12-15), and the time left.
    study_n="${STUDY_N:-8}"
    per=$(((400 + study_n - 1) / study_n))
    if [[ "${BDEM_GPU_BATCH:-auto}" == auto ]]; then
        left=$((T0 + ${DEADLINE:-560} - $(date +%s) - 30))
        # the check's benchmark; else STUDY_BENCH (the benchmark output of an earlier call
        # of the session, e.g. its docs/device/<date>/bench.txt); else STUDY_RATE
        bench="${STUDY_BENCH:--}"
        [[ -f "$logs/gpu-check/bench.log" ]] && bench="$logs/gpu-check/bench.log"
        read -r rate BDEM_GPU_BATCH min_s < <(bash scripts/study-batch.sh "$bench" "$per" "$left")
        # A shard is started only with time for one batch (a batch cut by the deadline
        # loses its runs).
        export GPU_STUDY_MIN_S="${GPU_STUDY_MIN_S:-$min_s}"
        echo "study: ${left} s left, rate ${rate} particle-steps/s, shards of ${per} -> batch ${BDEM_GPU_BATCH} (a shard starts with ${GPU_STUDY_MIN_S} s left or more)"
    fi
    export BDEM_GPU_BATCH
    # STUDY_SHARDS=auto: every shard in order; with GPU_STUDY_RESUME, those already done
    # there are passed over (scripts/gpu-study.sh), so the call goes on where the study is.
    [[ "$STUDY_SHARDS" == auto ]] && STUDY_SHARDS="$(seq -s ' ' 1 "$study_n")"
    # The fastest step form and tuning of the profile just run (its BEST line), unless
    # STUDY_FASTEST=0: every setting gives the same bits, so only the wall time changes.
    best="$(grep '^BEST ' "$OUT/profile.txt" 2>/dev/null | tail -1)"
    if [[ "${STUDY_FASTEST:-1}" != 0 && -n "$best" ]]; then
        export BDEM_GPU_PAIR_PASS="$(awk '{print $3}' <<<"$best")"
        export BDEM_KERNEL_DEFINES="$(cut -d' ' -f4- <<<"$best")"
        echo "study: the profile's fastest setting: BDEM_GPU_PAIR_PASS=$BDEM_GPU_PAIR_PASS BDEM_KERNEL_DEFINES=\"$BDEM_KERNEL_DEFINES\" ($(awk '{print $2}' <<<"$best") particle-steps/s)"
    fi
    # Checkpoints of unfinished runs do not come back from the device machine (too big):
    # run each batch in two segments only (20,000 steps, then the rest), not every 120 s.
    export BDEM_STUDY_CHECKPOINT_S="${BDEM_STUDY_CHECKPOINT_S:-100000}"
    if [[ "$BDEM_GPU_BATCH" -gt 0 ]]; then
        # shellcheck disable=SC2086
        BDEM_BIN="${BDEM_BIN:-.devbin/bdem}" bash scripts/gpu-study.sh $((T0 + ${DEADLINE:-560})) "$study_n" $STUDY_SHARDS -- ${STUDY_ARGS:-paper}
    else
        echo "study: no shard fits the time left; none started"
    fi
fi
exit $rc
