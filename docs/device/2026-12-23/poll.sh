#!/usr/bin/env bash
# poll.sh MAX_S [pack]: waits up to MAX_S s for the next stage of hold.sh to end, reports;
# with "pack", packs what is there into $OUT (archives split into pieces of 15 MiB).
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
[[ -f bench-side-by-side.txt ]] && grep -E "^==|^ +(100|400) " bench-side-by-side.txt
for d in unconfined cpu1000-confined cpu1000-unconfined; do
    [[ -d $d ]] && echo "$d: $(./bdem study status $d --counts)"
done
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
uptime
for f in gpu-check.txt bench-side-by-side.txt log unconfined.log; do [[ -f $f ]] && cp "$f" "$OUT/"; done
if [[ "${2:-}" == pack ]]; then
    tar cf - --exclude='*.png' --exclude=checkpoint.bin unconfined | gzip -6 | split -b 15M - "$OUT/unconfined.tar.gz."
    tar cf - --exclude='*.png' cpu1000-confined cpu1000-unconfined cpu1000-*.log | gzip -6 | split -b 15M - "$OUT/cpu1000.tar.gz."
    (cd "$OUT" && sha256sum *.tar.gz.* > SHA256SUMS)
fi
ls -la "$OUT"
