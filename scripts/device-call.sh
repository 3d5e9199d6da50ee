#!/usr/bin/env bash
# One call on the device machine (docs/performance.md "GPU: the step pipeline"): the GPU
# check (tests, determinism repeat, benchmark) and, if it passes and STUDY_SHARDS is set,
# shards of the paper study under a deadline (scripts/gpu-study.sh), everything packed
# into at most a few files under $OUT. Build here first and strip into .devbin/:
#   cargo build --release && cargo test --release --no-run
#   D=target/release/deps; for t in gpu_parity gpu_step_parity kernels_compile kernel_layout gpu_emulation; do
#     strip --strip-debug -o .devbin/$t "$(ls -t $D/$t-* | grep -v '\.d$' | head -1)"; done
#   strip --strip-debug -o .devbin/bdem target/release/bdem
# then run (with carry [".devbin"]):
#   STUDY_SHARDS="1 2" BDEM_GPU_BATCH=25 bash scripts/device-call.sh
# DEADLINE (s after the start, default 560) bounds the whole call; GPU_CHECK_SANITIZE=0 leaves
# out the compute-sanitizer rows of the check (about a minute). To go on with shards an
# earlier call left unfinished, put its shard-I-of-N.tar.gz files in .devstudy/ (ignored by
# git), carry it too (carry [".devbin", ".devstudy"]) and set GPU_STUDY_RESUME=.devstudy.
set -uo pipefail
OUT="${OUT:-out/device-call}"
mkdir -p "$OUT"
T0=$(date +%s)
nvidia-smi -L
logs="$(mktemp -d /tmp/bdem-gpu-check-logs.XXXXXX)"
OUT="$logs" GPU_CHECK_TIMEOUT="${GPU_CHECK_TIMEOUT:-120}" BDEM_BIN="${BDEM_BIN:-.devbin/bdem}" \
    GPU_BENCH_ARGS="${GPU_BENCH_ARGS:---threads 1,16 --steps 5000 --gpu-batch 1,100,400 --gpu-steps 10000}" \
    bash scripts/gpu-check.sh .devbin >"$OUT/check.txt" 2>&1
rc=$?
tar czf "$OUT/gpu-check-logs.tar.gz" -C "$logs" .
tail -60 "$OUT/check.txt"
echo "check rc=$rc after $(($(date +%s) - T0)) s"
if [[ $rc -eq 0 && -n "${STUDY_SHARDS:-}" ]]; then
    # shellcheck disable=SC2086
    BDEM_BIN="${BDEM_BIN:-.devbin/bdem}" bash scripts/gpu-study.sh $((T0 + ${DEADLINE:-560})) 8 $STUDY_SHARDS -- paper
fi
exit $rc
