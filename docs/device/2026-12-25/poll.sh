#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for a stage of hold.sh to end, reports;
# "pack" packs the logs and the two run folders (without PNGs).
source "$(dirname "$0")/../../../scripts/device-hold-lib.sh"
hold_wait "${1:-20}"
cd "$W" || exit 1
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    tar cf - --exclude='*.png' log gpu-check.txt cuda.log cpu.log cuda cpu 2>/dev/null | gzip -6 | split -b 15M - "$OUT/hold.tar.gz."
    (cd "$OUT" && sha256sum hold.tar.gz.* >SHA256SUMS)
fi
ls -la "$OUT"
