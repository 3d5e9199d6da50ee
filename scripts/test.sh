#!/usr/bin/env bash
# The whole test suite (unit, analytic, determinism, decks, CLI). Used by .ci/run.
# First the API documentation, with every rustdoc warning an error (broken intra-doc
# links, stray HTML in doc comments); src/lib.rs denies public items without a doc.
set -euo pipefail
cd "$(dirname "$0")/.."
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --locked --quiet
cargo test --release --locked "$@"
