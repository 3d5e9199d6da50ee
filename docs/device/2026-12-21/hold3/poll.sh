#!/usr/bin/env bash
# poll.sh MAX_S: waits up to MAX_S s for the next stage of hold.sh to end (or all of them),
# reports, and copies each finished stage's outputs once into $OUT (the confined runs as an
# archive split into pieces of 15 MiB).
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
[[ -f gpu-check.txt ]] && { echo "== gpu-check"; sed -n '/== summary/,$p' gpu-check.txt; }
[[ -f parity-variants.txt ]] && grep -E "^==|test result" parity-variants.txt
[[ -f bench-side-by-side.txt ]] && grep -E "^==|^ +(100|400) " bench-side-by-side.txt
[[ -d confined ]] && { echo "confined: $(./bdem study status confined --counts)"; tail -3 confined.log; }
nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
for f in gpu-check.txt parity-variants.txt bench-side-by-side.txt log; do [[ -f $f ]] && cp "$f" "$OUT/"; done
if [[ -f stage3.done && ! -f stage3.packed ]]; then
    { find confined/runs -mindepth 1 -maxdepth 1 -newer unpacked.stamp -printf 'confined/runs/%f\n'
      for p in sessions study.toml; do echo "confined/$p"; done; } >list3
    echo "stage3: packing $(grep -c runs/ list3) run folders"
    tar cf - --exclude='*.png' --exclude=checkpoint.bin -T list3 | gzip -6 | split -b 15M - "$OUT/confined-rest.tar.gz."
    cp confined.log "$OUT/confined.log"
    (cd "$OUT" && sha256sum confined-rest.tar.gz.* > confined-rest.SHA256SUMS)
    touch stage3.packed
fi
ls -la "$OUT"
