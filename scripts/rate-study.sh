#!/usr/bin/env bash
# Rate study: runs the paper preset at several top-wall speeds and prints sigma_c, E and
# their change from the next faster speed. Usage:
#   scripts/rate-study.sh [OUT_DIR] [SPEEDS...] -- [extra bdem run arguments]
# Default speeds 0.2 0.1 0.05 m/s. Results go to OUT_DIR/v<speed>/ (default out/rate).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/rate}; shift || true
speeds=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do speeds+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
[ ${#speeds[@]} -gt 0 ] || speeds=(0.2 0.1 0.05)
cargo build --release --locked -q
for v in "${speeds[@]}"; do
  ./target/release/bdem run --quiet --set loading.wall_speed_m_per_s="$v" --out "$out/v$v" "$@"
done
python3 - "$out" "${speeds[@]}" <<'PY'
import json, sys
out, speeds = sys.argv[1], sys.argv[2:]
rows = []
for v in speeds:
    s = json.load(open(f"{out}/v{v}/summary.json"))
    rows.append((float(v), s["sigma_c_pa"], s["eps_at_peak"], s["youngs_modulus_pa"], s["final_eps_yy"]))
print(f"{'v (m/s)':>8} {'sigma_c (MPa)':>14} {'eps_peak':>9} {'E (GPa)':>9} {'d sigma_c':>10} {'d E':>8} {'eps_end':>8}")
prev = None
for r in rows:
    ds = dE = ""
    if prev:
        ds = f"{100 * (r[1] - prev[1]) / prev[1]:+.2f}%"
        dE = f"{100 * (r[3] - prev[3]) / prev[3]:+.2f}%" if r[3] and prev[3] else "n/a"
    print(f"{r[0]:>8} {r[1] / 1e6:>14.3f} {r[2]:>9.4f} {(r[3] or float('nan')) / 1e9:>9.3f} {ds:>10} {dE:>8} {r[4]:>8.4f}")
    prev = r
PY
