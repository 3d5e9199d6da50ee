#!/usr/bin/env bash
# The whole test suite (unit, analytic, determinism, decks, CLI). Used by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --locked "$@"
