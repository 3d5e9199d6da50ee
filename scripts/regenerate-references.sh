#!/usr/bin/env bash
# Rebuilds reference_inputs/liggghts/: runs the cases of validation/cases/liggghts/ in bdem
# and in LIGGGHTS (Debian package `liggghts`, LIGGGHTS-PUBLIC 3.8.0) and stores, per case,
# the generated deck and data file with LIGGGHTS' dump and log, plus PROVENANCE.md
# (versions, command, date, sha256 of every file).
#
#   bash scripts/regenerate-references.sh            # every case (the folder is rebuilt)
#   bash scripts/regenerate-references.sh orbit      # only these cases (others kept)
#
# Run it when a case file or the deck generator (src/validate/liggghts.rs) changes:
# tests/liggghts_reference.rs fails on stale references. Exits non-zero if a comparison
# fails (the references are written all the same: they are LIGGGHTS' outputs).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v liggghts >/dev/null || { echo "liggghts is required: apt-get install liggghts" >&2; exit 1; }
refs=reference_inputs/liggghts
if [ "$#" -eq 0 ]; then
  rm -rf "$refs"
fi
mkdir -p "$refs"
cargo run --release --locked --quiet -- validate liggghts --report out/regenerate-references \
  --write-references "$refs" "$@"
