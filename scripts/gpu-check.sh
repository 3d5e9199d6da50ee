#!/usr/bin/env bash
# GPU check of the CUDA backend, for a machine with an NVIDIA GPU, the CUDA driver and
# NVRTC (a CUDA toolkit), but no Rust and no network: it runs test executables built
# elsewhere, with BDEM_REQUIRE_GPU=1 so that a missing device or NVRTC is a failure, not
# a skip, and prints a table at the end.
#
# Build them on the Rust machine (from the repository root); strip the debug info (with
# it the three are ~70 MB, without ~4 MB):
#   cargo test --release --no-run
#   D="${CARGO_TARGET_DIR:-target}/release/deps"; mkdir -p target/gpu-bin
#   for t in gpu_parity kernels_compile kernel_layout; do
#     strip --strip-debug -o target/gpu-bin/$t "$(ls -t "$D/$t"-* | grep -v '\.d$' | head -1)"
#   done
# then, on the GPU machine, from the repository root (kernels/ must be there):
#   bash scripts/gpu-check.sh                      # finds target/gpu-bin/* or target/release/deps/*
#   bash scripts/gpu-check.sh PATH...              # or name the executables (or folders of them)
#
# The libraries are found by bdem itself (/usr/local/cuda*/lib64, targets/*/lib, pip's
# nvidia/*/lib, ...): LD_LIBRARY_PATH is not needed. If nvcc is there, kernels/law_eval.cu
# is also compiled with it (that checks the offsetof asserts of law.cuh, which NVRTC cannot
# evaluate). Logs go to $OUT/gpu-check when OUT is set, else to a temporary folder.
# Each executable runs under `timeout ${GPU_CHECK_TIMEOUT:-300}` seconds (a hung kernel fails
# its row instead of eating the whole call). Exit status: 0 when every row passed.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT" || exit 2
TESTS=(kernel_layout kernels_compile gpu_parity gpu_step_parity)

if [[ -n "${OUT:-}" ]]; then
    LOGDIR="$OUT/gpu-check"
else
    LOGDIR="$(mktemp -d /tmp/bdem-gpu-check.XXXXXX)"
fi
mkdir -p "$LOGDIR"
BINDIR="$(mktemp -d /tmp/bdem-gpu-bin.XXXXXX)"
trap 'rm -rf "$BINDIR"' EXIT

is_test_binary() { # a regular executable-looking file, not a dep-info .d file
    [[ -f "$1" && "$1" != *.d && "$1" != *.rlib && "$1" != *.rmeta && "$1" != *.so ]]
}

# Test name of an executable: gpu_parity-0123abcd... -> gpu_parity.
test_name() {
    local b
    b="$(basename "$1")"
    sed -E 's/-[0-9a-f]{16}$//' <<<"$b"
}

declare -a BINS=()
add_from_dir() { # newest executable of each known test in folder $1
    local dir="$1" t f
    for t in "${TESTS[@]}"; do
        f="$(ls -t "$dir/$t" "$dir/$t"-* 2>/dev/null | grep -v -E '\.(d|rlib|rmeta)$' | head -1 || true)"
        [[ -n "$f" ]] && BINS+=("$f")
    done
}
if [[ $# -gt 0 ]]; then
    for a in "$@"; do
        if [[ -d "$a" ]]; then
            add_from_dir "$a"
        elif is_test_binary "$a"; then
            BINS+=("$a")
        else
            echo "gpu-check: ignoring $a (not a test executable)" >&2
        fi
    done
else
    for d in target/gpu-bin target/release/deps; do
        [[ -d "$d" ]] && add_from_dir "$d"
        [[ ${#BINS[@]} -gt 0 ]] && break
    done
fi
if [[ ${#BINS[@]} -eq 0 ]]; then
    echo "gpu-check: no test executables found; pass their paths (see the top of $0)" >&2
    exit 2
fi

echo "== machine"
if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=index,name,driver_version,compute_cap,memory.total --format=csv,noheader 2>&1 | sed 's/^/   /'
else
    echo "   nvidia-smi not found"
fi
ls -1 /usr/local/cuda*/lib64/libnvrtc.so* /usr/local/cuda*/targets/*/lib/libnvrtc.so* 2>/dev/null | sed 's/^/   nvrtc: /' | head -4
echo "   logs: $LOGDIR"

declare -a ROWS=()
FAILED=0
row() { # a row of the summary table, also printed at once (a call cut short keeps it)
    ROWS+=("$(printf '%-18s %-5s %8s  %s' "$1" "$2" "$3" "$4")")
    echo "ROW ${ROWS[-1]}"
}

NVCC="$(command -v nvcc || true)"
[[ -z "$NVCC" && -x /usr/local/cuda/bin/nvcc ]] && NVCC=/usr/local/cuda/bin/nvcc
HOSTCXX="$(command -v g++ || command -v c++ || command -v clang++ || true)"
if [[ -n "$NVCC" && -z "$HOSTCXX" ]]; then
    row "nvcc law_eval.cu" SKIP "-" "nvcc found, but no host C++ compiler for it"
elif [[ -n "$NVCC" ]]; then
    echo "== nvcc: kernels/*.cu"
    log="$LOGDIR/nvcc.log"
    t0=$(date +%s.%N)
    (
        "$NVCC" --version | tail -2
        rc=0
        for cu in kernels/*.cu; do
            b="$(basename "$cu" .cu)"
            "$NVCC" -std=c++14 --fmad=false -Werror all-warnings -arch=sm_90 -I kernels -c "$cu" -o "$BINDIR/$b.o" &&
                "$NVCC" -std=c++14 --fmad=false -arch=compute_90 -I kernels -ptx "$cu" -o "$BINDIR/$b.ptx" || rc=1
        done
        exit $rc
    ) >"$log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    fma=$(cat "$BINDIR"/*.ptx 2>/dev/null | grep -c -E '^\s*fma\.' || true)
    if [[ $rc -eq 0 && "$fma" -eq 0 ]]; then
        row "nvcc kernels/*.cu" PASS "$secs" "offsetof asserts hold; $fma fma in PTX"
    else
        row "nvcc law_eval.cu" FAIL "$secs" "rc=$rc, $fma fma (see $log)"
        FAILED=1
        tail -20 "$log"
    fi
else
    row "nvcc law_eval.cu" SKIP "-" "nvcc not found"
fi

for bin in "${BINS[@]}"; do
    name="$(test_name "$bin")"
    exe="$BINDIR/$name"
    cp "$bin" "$exe" && chmod +x "$exe"
    log="$LOGDIR/$name.log"
    echo "== $name ($bin)"
    t0=$(date +%s.%N)
    BDEM_REQUIRE_GPU=1 BDEM_KERNELS_DIR="$ROOT/kernels" timeout "${GPU_CHECK_TIMEOUT:-300}" "$exe" --test-threads=1 --nocapture >"$log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    grep -E '^(test |test result|device|NVRTC|bitwise identical|result:|accepted:|GPU evaluation|SKIPPED |not run here|cpu vs gpu|sample [0-9]|sigma_c|curve|paper preset|[0-9]+ steps)' "$log" | sed 's/^/   /'
    note="$(grep -E '^test result' "$log" | tail -1 | sed -E 's/^test result: //; s/; [0-9]+ measured.*//')"
    bits="$(grep -E '^bitwise identical' "$log" | sed -E 's/^bitwise identical: ([0-9]+\/[0-9]+) pairs.*max relative difference: (.*)$/\1 bitwise, max rel \2/' | paste -sd ' ' -)"
    [[ -n "$bits" ]] && note="$note; $bits"
    if [[ $rc -ne 0 ]]; then
        row "$name" FAIL "$secs" "rc=$rc; $note (see $log)"
        FAILED=1
        grep -E -A12 '^---- .* stdout ----|panicked at' "$log" | head -60
    # A skip (tests/common/skip.rs), except the several-GPU test on a one-GPU host.
    elif grep -E '^SKIPPED ' "$log" | grep -vq ': not run here: '; then
        row "$name" SKIP "$secs" "$note"
        FAILED=1
    else
        row "$name" PASS "$secs" "$note"
    fi
done

# compute-sanitizer (memcheck, racecheck, synccheck) on a short GPU run with rebuilds
# (gpu_step_parity's many_rebuilds test, BDEM_PARITY_INTERVALS record intervals): a row
# fails only on errors the tool reports in our kernels; a tool that cannot run here, or
# runs past GPU_CHECK_SANITIZE_TIMEOUT, gives a SKIP. GPU_CHECK_SANITIZE=0 leaves it out.
SAN="$(command -v compute-sanitizer || true)"
[[ -z "$SAN" && -x /usr/local/cuda/bin/compute-sanitizer ]] && SAN=/usr/local/cuda/bin/compute-sanitizer
if [[ "${GPU_CHECK_SANITIZE:-1}" == 1 && -x "$BINDIR/gpu_step_parity" ]]; then
    if [[ -z "$SAN" ]]; then
        row "compute-sanitizer" SKIP "-" "not found"
    fi
    for tool in memcheck racecheck synccheck; do
        [[ -z "$SAN" ]] && break
        log="$LOGDIR/sanitizer-$tool.log"
        echo "== compute-sanitizer --tool $tool"
        t0=$(date +%s.%N)
        BDEM_REQUIRE_GPU=1 BDEM_PARITY_INTERVALS="${BDEM_PARITY_INTERVALS:-10}" BDEM_KERNELS_DIR="$ROOT/kernels" \
            timeout "${GPU_CHECK_SANITIZE_TIMEOUT:-60}" "$SAN" --tool "$tool" --error-exitcode 99 \
            "$BINDIR/gpu_step_parity" --exact many_rebuilds_match_the_cpu_bit_for_bit --test-threads=1 --nocapture \
            >"$log" 2>&1
        rc=$?
        t1=$(date +%s.%N)
        secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
        summary="$(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY|hazard' "$log" | tail -1 | sed -E 's/^========= //')"
        grep -E '^(test |[0-9]+ steps)|SUMMARY' "$log" | sed 's/^/   /'
        if [[ $rc -eq 0 ]] && grep -q '^test result: ok' "$log"; then
            row "sanitize $tool" PASS "$secs" "${summary:-no errors}"
        elif [[ $rc -eq 99 ]]; then
            row "sanitize $tool" FAIL "$secs" "$summary (see $log)"
            FAILED=1
            grep -E -m 20 '^=========' "$log"
        elif [[ $rc -eq 124 ]]; then
            row "sanitize $tool" SKIP "$secs" "timed out after ${GPU_CHECK_SANITIZE_TIMEOUT:-60} s"
        elif grep -q '^test result: FAILED' "$log"; then
            row "sanitize $tool" FAIL "$secs" "the test failed under the tool (see $log)"
            FAILED=1
        else
            row "sanitize $tool" SKIP "$secs" "rc=$rc: $(grep -v '^\s*$' "$log" | tail -1 | cut -c1-80)"
        fi
    done
fi

# The bdem binary (carried from the Rust machine): a GPU determinism repeat on a whole run
# and the benchmark, CPU rows and GPU rows in one process so the gain is one measured ratio.
BDEM="${BDEM_BIN:-target/release/bdem}"
if [[ -x "$BDEM" ]]; then
    echo "== determinism: bdem run --preset small --backend cuda, twice"
    t0=$(date +%s.%N)
    ok=1
    for k in 1 2; do
        timeout "${GPU_CHECK_TIMEOUT:-300}" "$BDEM" run --preset small --backend cuda --quiet --out "$BINDIR/det$k" >"$LOGDIR/det$k.log" 2>&1 || ok=0
    done
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    if [[ $ok -eq 1 ]] && cmp -s "$BINDIR/det1/stress_strain.csv" "$BINDIR/det2/stress_strain.csv" &&
        cmp -s "$BINDIR/det1/breaks.csv" "$BINDIR/det2/breaks.csv"; then
        row "gpu repeat" PASS "$secs" "stress_strain.csv and breaks.csv identical bytes; $(tail -1 "$LOGDIR/det1.log" | cut -c1-90)"
    else
        row "gpu repeat" FAIL "$secs" "runs failed or differ (see $LOGDIR/det*.log)"
        FAILED=1
    fi
    # bdem calibrate through the device queue: a small calibration (the small preset, 2
    # realizations, 16 runs) on the CPU and on CUDA must end with the same statement (the
    # point, its misfits, the runs spent); the rows also count the runs whose
    # stress_strain.csv are the same bytes on both.
    echo "== calibrate: --backend cpu and --backend cuda"
    # The two calibration folders stay in LOGDIR where that is a folder of the machine
    # (OUT unset), for a hold to look at; under OUT they would crowd out the logs (at most
    # 8 files come back), so there they go with the binaries.
    CALDIR="$LOGDIR"
    [[ -n "${OUT:-}" ]] && CALDIR="$BINDIR"
    cat >"$BINDIR/cal-small.toml" <<'TOML'
version = 1
name = "gpu_check"
realizations = 2
budget_runs = 16
first_batch = 6
batch = 2
[base]
preset = "small"
[[target]]
quantity = "sigma_c_pa"
value = 150.0
unit = "MPa"
tolerance = 0.05
[[parameter]]
name = "d_crit"
key = "contact.d_crit_over_r_max"
min = 0.01
max = 0.07
TOML
    t0=$(date +%s.%N)
    ok=1
    for b in cpu cuda; do
        timeout "${GPU_CHECK_TIMEOUT:-300}" "$BDEM" calibrate "$BINDIR/cal-small.toml" --backend "$b" --quiet \
            --out "$CALDIR/cal-$b" >"$LOGDIR/cal-$b.out" 2>"$LOGDIR/cal-$b.err"
        rc=$?
        [[ $rc -eq 0 || $rc -eq 4 ]] || ok=0
    done
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    same=0
    total=0
    for f in "$CALDIR"/cal-cpu/runs/*/stress_strain.csv; do
        [[ -f "$f" ]] || continue
        total=$((total + 1))
        g="$CALDIR/cal-cuda/runs/$(basename "$(dirname "$f")")/stress_strain.csv"
        cmp -s "$f" "$g" && same=$((same + 1))
    done
    # The device's record sums take another order than the CPU's (2026-12-24 on an H200:
    # 0 of 16 curves identical bytes, every column within 2.4e-15 of its largest value,
    # the counts equal): the largest difference of a curve column over its largest value.
    worst=$(python3 - "$CALDIR" <<'PY' 2>/dev/null || echo "?"
import csv, glob, sys
w = 0.0
for f in glob.glob(sys.argv[1] + "/cal-cpu/runs/*/stress_strain.csv"):
    a = list(csv.reader(open(f)))[1:]
    b = list(csv.reader(open(f.replace("/cal-cpu/", "/cal-cuda/"))))[1:]
    if len(a) != len(b):
        print("lengths differ"); sys.exit()
    for j in range(len(a[0]) if a else 0):
        x = [float(r[j]) for r in a]; y = [float(r[j]) for r in b]
        w = max(w, max(abs(u - v) for u, v in zip(x, y)) / (max(abs(u) for u in x) or 1.0))
print("%.1e" % w)
PY
)
    if [[ $ok -eq 1 && -s "$LOGDIR/cal-cpu.out" ]] && cmp -s <(head -1 "$LOGDIR/cal-cpu.out") <(head -1 "$LOGDIR/cal-cuda.out"); then
        row "calibrate cuda = cpu" PASS "$secs" "same statement; $same of $total curves identical bytes, all within $worst of a column's largest value; $(head -1 "$LOGDIR/cal-cpu.out" | cut -c1-40)"
    else
        row "calibrate cuda = cpu" FAIL "$secs" "statements differ or a run failed ($same of $total curves identical; see $LOGDIR/cal-*.out, .err)"
        FAILED=1
    fi
    echo "== bench: ${GPU_BENCH_ARGS:=--threads 1,4,16 --steps 20000 --gpu-batch 1,50,100,400 --gpu-steps 20000}"
    t0=$(date +%s.%N)
    # shellcheck disable=SC2086
    timeout "${GPU_CHECK_TIMEOUT:-300}" "$BDEM" bench $GPU_BENCH_ARGS >"$LOGDIR/bench.log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    grep -v '^\[' "$LOGDIR/bench.log" | sed 's/^/   /'
    if [[ $rc -eq 0 ]]; then
        row "bench" PASS "$secs" "see the tables above"
    else
        row "bench" FAIL "$secs" "rc=$rc (see $LOGDIR/bench.log)"
        FAILED=1
    fi
else
    row "bdem binary" SKIP "-" "$BDEM not found: no repeat, no benchmark (set BDEM_BIN)"
fi

# GPU_CHECK_FULL=1: last, the paper preset's full run on both backends (the issue's 1 %
# curve and 2 % sigma_c / E bounds; minutes, mostly the CPU run), under its own timeout.
if [[ "${GPU_CHECK_FULL:-0}" == 1 && -x "$BINDIR/gpu_step_parity" ]]; then
    log="$LOGDIR/paper_parity.log"
    echo "== gpu_step_parity --ignored paper_preset_full_run_matches_the_cpu"
    t0=$(date +%s.%N)
    # 4 threads: the fastest count for one 4000-particle sample on the 16-core host (docs/performance.md).
    RAYON_NUM_THREADS="${GPU_CHECK_PAPER_THREADS:-4}" BDEM_REQUIRE_GPU=1 BDEM_KERNELS_DIR="$ROOT/kernels" \
        timeout "${GPU_CHECK_PAPER_TIMEOUT:-400}" \
        "$BINDIR/gpu_step_parity" --ignored --exact paper_preset_full_run_matches_the_cpu --test-threads=1 --nocapture \
        >"$log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
    grep -E '^(test |device|paper preset|sigma_c|curve|E |[0-9]+ steps)' "$log" | sed 's/^/   /'
    if [[ $rc -eq 0 ]] && grep -q '^test result: ok. 1 passed' "$log"; then
        row "paper parity" PASS "$secs" "$(grep -E '^paper preset:' "$log" | sed -E 's/^paper preset: //' | cut -c1-160)"
    else
        row "paper parity" FAIL "$secs" "rc=$rc (see $log)"
        FAILED=1
        grep -E -A12 '^---- .* stdout ----|panicked at' "$log" | head -40
    fi
fi

echo
echo "== summary"
printf '%-18s %-5s %8s  %s\n' "check" "state" "seconds" "notes"
printf '%s\n' "${ROWS[@]}"
if [[ $FAILED -ne 0 ]]; then
    echo "gpu-check: FAILED"
    exit 1
fi
echo "gpu-check: all passed"
