#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for the next stage of hold.sh to end, reports;
# "pack" packs the local-damping study as it stands (stopping it first if running) and the logs.
W=/tmp/hold
max="${1:-25}"
start=$(date +%s)
n0=$(ls "$W"/*.done 2>/dev/null | wc -l)
while (($(date +%s) - start < max)); do
    n=$(ls "$W"/*.done 2>/dev/null | wc -l)
    [[ $n -gt $n0 ]] && break
    sleep 2
done
cd "$W" || exit 1
cat log
[[ -f gpu-check.txt ]] && { echo "== gpu-check"; sed -n '/== summary/,$p' gpu-check.txt | head -30; }
[[ -f stage1.txt ]] && { echo "== stage1"; cat stage1.txt | tail -30; }
[[ -d local ]] && echo "local: $(./bdem study status local --counts)"
tail -c 400 local.log 2>/dev/null; echo
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ "${2:-}" == pack ]]; then
    [[ -f stage2.done ]] || { pkill -INT -f '[-]-out local'; sleep 5; }
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' --exclude='*.vtu' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    (cd "$OUT" && sha256sum local.tar.gz.* >SHA256SUMS.local)
    cp log gpu-check.txt stage1.txt local.log "$OUT/" 2>/dev/null
fi
ls -la "$OUT"
