#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for a stage of hold.sh to end, reports;
# "pack" stops what still runs (SIGINT; finished runs are stored) and packs the
# local-damping study, the two paper-size calibrations and the logs.
source "$(dirname "$0")/../../../scripts/device-hold-lib.sh"
hold_wait "${1:-20}"
cd "$W" || exit 1
[[ -d local ]] && echo "local: $(./bdem study status local --counts 2>&1)"
for c in twin size; do
    [[ -d cal-$c/runs ]] && echo "cal-$c: $(ls cal-$c/runs | wc -l) run folders; $(grep -v '^b[0-9]' cal-$c.err | tail -2)"
done
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    [[ -f stage2.done ]] || { pkill -INT -f '[-]-out local'; }
    pkill -INT -f '[-]-out cal-'
    sleep 6
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' --exclude='*.vtu' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    # the calibrations' runs without breaks.csv (the break logs of 4000-particle runs would
    # not fit the 8 files of 16 MiB that come back; summary.json counts the breaks)
    tar cf - --exclude='checkpoint.bin*' --exclude='breaks.csv' log gpu-check.txt \
        local-slice.log local.log cal-twin cal-twin.out cal-twin.err paper-twin.toml \
        cal-size cal-size.out cal-size.err paper-size.toml | gzip -6 | split -b 15M - "$OUT/logs.tar.gz."
    (cd "$OUT" && sha256sum local.tar.gz.* logs.tar.gz.* >SHA256SUMS)
fi
ls -la "$OUT"
