#!/usr/bin/env bash
# The whole test suite (unit, analytic, determinism, decks, CLI). Used by .ci/run.
# First the API documentation, with every rustdoc warning an error (broken intra-doc
# links, stray HTML in doc comments); src/lib.rs denies public items without a doc. Then
# clippy on every target with its warnings errors (clean since 2026-12-24); where the
# toolchain has no clippy the script says so in one line and the lint is not counted.
#
# Then the tests. The checks against closed forms are kept in target/closed-forms.csv.
# A test that finds no CUDA device, no NVRTC or no peer code passes
# without checking anything; it appends `SKIPPED <binary>::<test>: <reason>` to the file
# named by BDEM_SKIP_LOG (tests/common/skip.rs), and the last line printed here counts
# them: "N of M passed tests only skipped: <reason> (<tests>); ...", or "none of M passed
# tests skipped". A failing test still fails the script (its exit status is cargo's).
#
# Golden outputs are insta snapshots (tests/snapshots/*.snap). INSTA_UPDATE defaults to
# `no` here: a changed or missing snapshot fails the test and nothing is written (so CI,
# through .ci/run, fails on it). To accept a change on purpose, run the test with
# INSTA_UPDATE=always (rewrites the .snap files; review them with `git diff`) or
# INSTA_UPDATE=new (writes .snap.new files for `cargo insta review`); README "Snapshots".
set -euo pipefail
cd "$(dirname "$0")/.."
export INSTA_UPDATE="${INSTA_UPDATE:-no}"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --locked --quiet
if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --release --locked --all-targets --quiet -- -D warnings
else
    echo "clippy is not installed with this toolchain: the lint did not run (rustup component add clippy)"
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export BDEM_SKIP_LOG="$work/skipped.log"
: >"$BDEM_SKIP_LOG"
# The checks against closed forms (tests/common/tol.rs closed_form) record themselves here;
# kept as target/closed-forms.csv for `bdem validate --closed-forms` (VERIFICATION.md).
export BDEM_CLOSED_FORMS="$work/closed-forms.csv"
: >"$BDEM_CLOSED_FORMS"
status=0
# stdout through tee for the "test result:" lines; stderr (cargo's own lines) untouched.
cargo test --release --locked "$@" | tee "$work/stdout.log" || status=$?
# The Python package (python/): the wheel built and installed into target/pyenv, its
# pytest suite against the binary just tested (BDEM_SKIP_PYTHON=1 leaves it out, e.g. with
# a test filter). Its "N passed" line joins the count below.
if [[ -z "${BDEM_SKIP_PYTHON:-}" ]]; then
    bash scripts/python-test.sh 2>&1 | tee "$work/python.log" || status=$?
    awk '/ passed/ { for (i = 1; i < NF; i++) if ($(i + 1) ~ /^passed/) print "test result: ok. " $i " passed; (python)" }' \
        "$work/python.log" >>"$work/stdout.log"
fi

mkdir -p target && cp "$BDEM_CLOSED_FORMS" target/closed-forms.csv
echo "closed forms: $(sort -u target/closed-forms.csv | wc -l) checks recorded in target/closed-forms.csv" \
    "(bdem validate --closed-forms target/closed-forms.csv writes them into VERIFICATION.md)"

passed="$(awk '/^test result:/ { for (i = 1; i < NF; i++) if ($(i + 1) ~ /^passed;?$/) n += $i } END { print n + 0 }' \
    "$work/stdout.log")"
# One line per skipped test (a test records one skip), grouped by reason.
sort -u "$BDEM_SKIP_LOG" | awk -v passed="$passed" '
    /^SKIPPED / {
        rest = substr($0, 9); i = index(rest, ": ")
        name = substr(rest, 1, i - 1); why = substr(rest, i + 2)
        if (!(why in tests)) { order[++k] = why; tests[why] = name } else tests[why] = tests[why] ", " name
        n++
    }
    END {
        if (n == 0) { printf "none of %d passed tests skipped\n", passed; exit }
        line = sprintf("%d of %d passed tests only skipped: ", n, passed)
        for (j = 1; j <= k; j++) line = line (j > 1 ? "; " : "") order[j] " (" tests[order[j]] ")"
        print line
    }'
exit "$status"
