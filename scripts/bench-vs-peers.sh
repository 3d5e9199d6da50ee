#!/usr/bin/env bash
# Times, in one run, the bonded-sample compression step of `bdem bench` (the paper preset:
# 4000 material particles, the wall rows, 8083 bonds, the top row moving) and the same step
# on the same positions, radii, walls and bonds in LIGGGHTS-PUBLIC 3.8.0 (its harmonic-bond
# form) and YADE 2023.02a (CohFrictMat + ScGeom6D + CohesionMoment), the peers' inputs
# written by bdem (`bdem bench --peer-inputs DIR`, src/validate/peer_bench.rs). Prints
# material particle-steps/s of each code, single thread each (bdem also with all threads),
# the ratios bdem/LIGGGHTS and bdem/YADE, and the command lines used; writes the same to
# OUT/results.txt.
#
#   bash scripts/bench-vs-peers.sh                       # about a minute with the build done
#   bash scripts/bench-vs-peers.sh --steps 50000 --liggghts-steps 50000 --yade-steps 10000
#   bash scripts/bench-vs-peers.sh --out out/bvp
#
# Needs `liggghts` and `yade` on PATH (apt-get install --no-install-recommends liggghts yade).
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=20000
LSTEPS=20000
YSTEPS=3000
OUT=out/bench-vs-peers
while [ "$#" -gt 0 ]; do
  case "$1" in
    --steps) STEPS="$2"; shift 2 ;;
    --liggghts-steps) LSTEPS="$2"; shift 2 ;;
    --yade-steps) YSTEPS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    *) echo "unknown argument $1 (see the header of $0)" >&2; exit 2 ;;
  esac
done
for p in liggghts yade python3; do
  command -v "$p" >/dev/null || { echo "$p is required: apt-get install --no-install-recommends $p" >&2; exit 1; }
done
cargo build --release --locked --quiet
BDEM="${CARGO_TARGET_DIR:-target}/release/bdem"
NT=$(nproc)
THREADS=1
[ "$NT" -gt 1 ] && THREADS="1,$NT"
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

CMD_B="$BDEM bench --steps $STEPS --threads $THREADS --json --peer-inputs $OUT --liggghts-steps $LSTEPS --yade-steps $YSTEPS"
CMD_L="liggghts -in in.bench -log log.liggghts -echo none"
CMD_Y="yade -j1 -n -x script.py"
echo "bdem:     $CMD_B" >&2
$CMD_B > "$OUT/bdem.json"
echo "LIGGGHTS: (cd $OUT/liggghts && $CMD_L)" >&2
(cd "$OUT/liggghts" && $CMD_L > screen.txt 2>&1)
echo "YADE:     (cd $OUT/yade && $CMD_Y)" >&2
(cd "$OUT/yade" && OMP_NUM_THREADS=1 $CMD_Y > log.yade 2>&1)

COMMIT=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
DIRTY=$(git diff --quiet 2>/dev/null || echo "+changes")
CPU=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')
LVER=$(dpkg-query -W -f='${Version}' liggghts 2>/dev/null || echo "?")
YVER=$(dpkg-query -W -f='${Version}' yade 2>/dev/null || echo "?")
python3 - "$OUT" "$COMMIT$DIRTY" "$CPU" "$NT" "$LVER" "$YVER" "$CMD_B" "$CMD_L" "$CMD_Y" <<'EOF' | tee "$OUT/results.txt"
import json, re, sys, datetime
out, commit, cpu, nt, lver, yver, cmd_b, cmd_l, cmd_y = sys.argv[1:]
b = json.load(open(out + "/bdem.json"))
rows = b["rows"]
n = rows[0]["particles"]
log = open(out + "/liggghts/log.liggghts").read()
loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
if not loops:
    sys.exit("no Loop time line in the LIGGGHTS log: " + out + "/liggghts/log.liggghts")
l_secs, l_procs, l_steps, l_atoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2]), int(loops[-1][3])
l_pss = n * l_steps / l_secs
ylog = open(out + "/yade/log.yade").read()
m = re.search(r"BENCH steps (\d+) seconds ([0-9.eE+-]+) free (\d+) bodies (\d+) interactions (\d+) intact (\d+)", ylog)
if not m:
    sys.exit("no BENCH line in the YADE log: " + out + "/yade/log.yade")
y_steps, y_secs, y_free, y_bodies, y_inter, y_intact = int(m[1]), float(m[2]), int(m[3]), int(m[4]), int(m[5]), int(m[6])
y_pss = y_free * y_steps / y_secs
b1 = next(r for r in rows if r["threads"] == 1)
print("bench-vs-peers: %s UTC, commit %s" % (datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M"), commit))
print("machine: %s, %s cores; LIGGGHTS-PUBLIC 3.8.0 (Debian %s), YADE (Debian %s)" % (cpu, nt, lver, yver))
print("sample: %d material + %d wall particles, %d bonds; particle-steps/s count the material particles"
      % (n, rows[0]["particles_with_walls"] - n, b1["bonds_intact"]))
print()
print("%-34s %7s %8s %9s %14s" % ("code", "threads", "steps", "seconds", "p-steps/s"))
for r in rows:
    print("%-34s %7d %8d %9.3f %14.4e" % ("bdem", r["threads"], r["steps"], r["seconds"], r["particle_steps_per_s"]))
print("%-34s %7d %8d %9.3f %14.4e" % ("LIGGGHTS (harmonic bonds)", l_procs, l_steps, l_secs, l_pss))
print("%-34s %7d %8d %9.3f %14.4e" % ("YADE (CohFrictMat, CohesionMoment)", 1, y_steps, y_secs, y_pss))
print()
print("ratio bdem/LIGGGHTS (1 thread each): %.2f" % (b1["particle_steps_per_s"] / l_pss))
print("ratio bdem/YADE     (1 thread each): %.2f" % (b1["particle_steps_per_s"] / y_pss))
ball = max(rows, key=lambda r: r["threads"])
if ball["threads"] > 1:
    print("ratio bdem (%d threads)/LIGGGHTS (1): %.2f; /YADE (1): %.2f"
          % (ball["threads"], ball["particle_steps_per_s"] / l_pss, ball["particle_steps_per_s"] / y_pss))
print()
print("LIGGGHTS: %d atoms; YADE: %d bodies, %d real interactions, %d intact bonds after the run"
      % (l_atoms, y_bodies, y_inter, y_intact))
print("commands:")
print("  " + cmd_b)
print("  (cd %s/liggghts && %s)" % (out, cmd_l))
print("  (cd %s/yade && OMP_NUM_THREADS=1 %s)" % (out, cmd_y))
EOF
