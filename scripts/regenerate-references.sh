#!/usr/bin/env bash
# Rebuilds the stored peer outputs the reference tests compare bdem against:
#   reference_inputs/liggghts/  LIGGGHTS (Debian `liggghts`, LIGGGHTS-PUBLIC 3.8.0): per case
#                               of validation/cases/liggghts/ the generated deck and data file
#                               with LIGGGHTS' dump and log;
#   reference_inputs/yade/      YADE (Debian `yade`, 2023.02a): per case of
#                               validation/cases/yade/ the generated script, the output it
#                               made YADE write and YADE's screen output;
# each with PROVENANCE.md (versions, command, date, sha256 of every file).
#
#   bash scripts/regenerate-references.sh                 # both peers, every case (folders rebuilt)
#   bash scripts/regenerate-references.sh liggghts        # one peer, every case
#   bash scripts/regenerate-references.sh yade bond_shear # one peer, only these cases (others kept)
#   bash scripts/regenerate-references.sh orbit           # LIGGGHTS cases (as before: no peer named)
#
# Run it when a case file or a generator (src/validate/peer/liggghts.rs, src/validate/peer/yade.rs)
# changes: tests/liggghts_reference.rs and tests/yade_reference.rs fail on stale
# references. Exits non-zero if a comparison fails (the references are written all the
# same: they are the peer's outputs).
set -euo pipefail
cd "$(dirname "$0")/.."
regen() {
  local peer="$1"; shift
  command -v "$peer" >/dev/null || { echo "$peer is required: apt-get install --no-install-recommends $peer" >&2; exit 1; }
  local refs="reference_inputs/$peer"
  if [ "$#" -eq 0 ]; then
    rm -rf "$refs"
  fi
  mkdir -p "$refs"
  cargo run --release --locked --quiet -- validate "$peer" --report out/regenerate-references \
    --write-references "$refs" "$@"
}
case "${1:-}" in
  "") regen liggghts; regen yade ;;
  liggghts|yade) peer="$1"; shift; regen "$peer" "$@" ;;
  *) regen liggghts "$@" ;;
esac
