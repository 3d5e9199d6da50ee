#!/usr/bin/env bash
# poll.sh MAX_S [pack|packlocal]: waits up to MAX_S s for the next stage of hold.sh to end,
# reports; "pack" packs the unconfined study into $OUT (pieces of 15 MiB), "packlocal" the
# local-damping study as it stands (stopping it first) and the logs.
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
for d in unconfined local; do
    [[ -d $d ]] && echo "$d: $(./bdem study status $d --counts)"
done
tail -c 600 unconfined.log 2>/dev/null; echo
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
uptime
if [[ "${2:-}" == pack ]]; then
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' unconfined | gzip -6 | split -b 15M - "$OUT/unconfined.tar.gz."
    (cd "$OUT" && sha256sum unconfined.tar.gz.* >SHA256SUMS.unconfined)
    cp gpu-check.txt log "$OUT/"
fi
if [[ "${2:-}" == packlocal ]]; then
    pkill -INT -f '[-]-out local' ; sleep 5
    tar cf - --exclude='*.png' --exclude='checkpoint.bin*' local | gzip -6 | split -b 15M - "$OUT/local.tar.gz."
    (cd "$OUT" && sha256sum local.tar.gz.* >SHA256SUMS.local)
    cp log unconfined.log local.log "$OUT/"
fi
ls -la "$OUT"
