#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for a stage of hold.sh to end, reports;
# "pack" stops the study if it still runs (SIGINT; finished runs are stored) and packs
# it and the logs.
source "$(dirname "$0")/../../../scripts/device-hold-lib.sh"
hold_wait "${1:-20}"
cd "$W" || exit 1
[[ -d local ]] && echo "local: $(./bdem study status local --counts 2>&1)"
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    [[ -f stage1.done ]] || pkill -INT -f '[-]-out local'
    sleep 6
    ./bdem study status local >local-status.txt 2>&1
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' --exclude='*.vtu' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    tar cf - log gpu-check.txt local.log local-status.txt | gzip -6 | split -b 15M - "$OUT/logs.tar.gz."
    (cd "$OUT" && sha256sum local.tar.gz.* logs.tar.gz.* >SHA256SUMS)
fi
ls -la "$OUT"
