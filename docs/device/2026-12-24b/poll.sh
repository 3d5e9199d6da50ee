#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for a stage of hold.sh to end, reports;
# "pack" stops what still runs (SIGINT; finished runs are stored) and packs the
# local-damping study, the paper-size calibration and the logs.
W=/tmp/hold
max="${1:-20}"
start=$(date +%s)
n0=$(ls "$W"/*.done 2>/dev/null | wc -l)
while (($(date +%s) - start < max)); do
    n=$(ls "$W"/*.done 2>/dev/null | wc -l)
    [[ $n -gt $n0 ]] && break
    sleep 2
done
cd "$W" || exit 1
cat log
[[ -f gpu-check.txt ]] && { echo "== gpu-check"; sed -n '/== summary/,$p' gpu-check.txt | head -12; }
[[ -d local ]] && echo "local: $(./bdem study status local --counts 2>&1)"
[[ -d cal-paper/runs ]] && echo "cal-paper: $(ls cal-paper/runs | wc -l) run folders; $(grep -v '^b[0-9]' cal-paper.err | tail -2)"

nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    [[ -f stage2.done ]] || { pkill -INT -f '[-]-out local'; }
    pkill -INT -f '[-]-out cal-paper'
    sleep 6
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' --exclude='*.vtu' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    tar czf "$OUT/logs.tar.gz" --exclude='checkpoint.bin*' log gpu-check.txt local-slice.log local.log \
        cal-paper cal-paper.out cal-paper.err paper-size.toml
    (cd "$OUT" && sha256sum local.tar.gz.* logs.tar.gz >SHA256SUMS)
fi
ls -la "$OUT"
