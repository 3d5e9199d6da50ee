#!/usr/bin/env bash
# Builds bdem and runs the uniaxial test on the embedded paper preset into out/paper.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked
./target/release/bdem run --out out/paper "$@"
