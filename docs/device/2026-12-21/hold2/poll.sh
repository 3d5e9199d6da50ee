#!/usr/bin/env bash
# poll.sh MAX_S: waits up to MAX_S s for the next stage of hold.sh to end, reports, and packs
# each finished stage once into $OUT (split into pieces of 15 MiB).
W=/tmp/hold
max="${1:-500}"
start=$(date +%s)
n0=$(ls "$W"/*.done 2>/dev/null | wc -l)
while (($(date +%s) - start < max)); do
    n=$(ls "$W"/*.done 2>/dev/null | wc -l)
    [[ $n -gt $n0 || -f "$W/stage3.done" ]] && break
    sleep 3
done
cd "$W" || exit 1
cat log
for f in study.log confined.log profile.log; do [[ -f $f ]] && { echo "== $f"; tail -4 "$f"; }; done
[[ -d study ]] && echo "study: $(./bdem study status study --counts)"
[[ -d confined ]] && echo "confined: $(./bdem study status confined --counts)"
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
if [[ -f stage1.done && ! -f stage1.packed ]]; then
    { find study/runs -mindepth 1 -maxdepth 1 -newer unpacked.stamp -printf 'study/runs/%f\n'
      for p in sessions study.toml results.csv report.md regression.json figures; do [[ -e study/$p ]] && echo "study/$p"; done; } >list1
    echo "stage1: packing $(grep -c runs/ list1) run folders"
    tar cf - --exclude='*.png' --exclude=checkpoint.bin -T list1 | gzip -6 | split -b 15M - "$OUT/unconfined-rest.tar.gz."
    cp study.log "$OUT/study.log"
    touch stage1.packed
fi
if [[ -f stage2.done && ! -f stage2.packed ]]; then
    tar czf "$OUT/confined-mu0.1.tar.gz" --exclude='*.png' --exclude=checkpoint.bin confined
    cp confined.log "$OUT/confined.log"
    touch stage2.packed
fi
if [[ -f stage3.done && ! -f stage3.packed ]]; then
    cp profile.txt profile.log "$OUT/" 2>/dev/null
    touch stage3.packed
fi
cp log "$OUT/hold.log"
ls -la "$OUT"
