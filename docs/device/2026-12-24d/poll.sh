#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for a stage of hold.sh to end, reports;
# "pack" stops what still runs (SIGINT; finished runs are stored) and packs the CUDA twin
# calibration, the local-damping slice and the logs.
source "$(dirname "$0")/../../../scripts/device-hold-lib.sh"
hold_wait "${1:-20}"
cd "$W" || exit 1
[[ -d local ]] && echo "local: $(./bdem study status local --counts 2>&1)"
[[ -d cal-twin-cuda/runs ]] && echo "cal-twin-cuda: $(ls cal-twin-cuda/runs | wc -l) run folders; $(grep -v '^b[0-9]' cal-twin-cuda.err | tail -2)"
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    pkill -INT -f '[-]-out local'
    pkill -INT -f '[-]-out cal-'
    sleep 6
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' --exclude='*.vtu' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    # the calibration's runs without breaks.csv (summary.json counts the breaks)
    tar cf - --exclude='checkpoint.bin*' --exclude='breaks.csv' log gpu-check.txt \
        local-slice.log cal-twin-cuda cal-twin-cuda.out cal-twin-cuda.err paper-twin.toml \
        | gzip -6 | split -b 15M - "$OUT/logs.tar.gz."
    (cd "$OUT" && sha256sum local.tar.gz.* logs.tar.gz.* >SHA256SUMS)
fi
ls -la "$OUT"
