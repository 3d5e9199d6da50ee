#!/usr/bin/env bash
# Builds bdem and the GPU test executables in release mode and strips them into .devbin/
# (ignored by git; add `/.devbin/` to .git/info/exclude once), ready to be carried to the
# device machine for scripts/device-call.sh (carry [".devbin"]). With KEEP_BASE=NAME, the
# bdem already in .devbin/ is kept first as .devbin/bdem-NAME (a baseline for
# PROFILE_BASE_BIN of scripts/gpu-profile.sh). With BASE=REV, bdem of commit REV is built
# first, in a worktree of its own with its own target folder (/tmp/bdem-base-REV: sharing
# ./target confuses cargo's freshness checks, the same crate from two source trees), into
# .devbin/bdem-REV (kept if already there). Writes the commit into .devbin/COMMIT
# ("+dirty" when the tree has uncommitted changes).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p .devbin
if [[ -n "${KEEP_BASE:-}" && -f .devbin/bdem ]]; then
    cp .devbin/bdem ".devbin/bdem-$KEEP_BASE"
fi
if [[ -n "${BASE:-}" && ! -f ".devbin/bdem-$BASE" ]]; then
    wt="/tmp/bdem-base-$BASE"
    [[ -d "$wt" ]] || git worktree add --detach "$wt" "$BASE"
    cargo build --release --bin bdem --manifest-path "$wt/Cargo.toml" --target-dir "$wt/target"
    strip --strip-debug -o ".devbin/bdem-$BASE" "$wt/target/release/bdem"
fi
cargo build --release
cargo test --release --no-run
D="${CARGO_TARGET_DIR:-target}/release/deps"
for t in gpu_parity gpu_step_parity kernels_compile kernel_layout gpu_emulation; do
    f="$(ls -t "$D/$t"-* | grep -v -E '\.(d|rlib|rmeta)$' | head -1)"
    strip --strip-debug -o ".devbin/$t" "$f"
done
strip --strip-debug -o .devbin/bdem "${CARGO_TARGET_DIR:-target}/release/bdem"
c="$(git log -1 --format=%h)"
[[ -z "$(git status --porcelain --untracked-files=no)" ]] || c="$c+dirty"
echo "$c" >.devbin/COMMIT
du -sh .devbin
