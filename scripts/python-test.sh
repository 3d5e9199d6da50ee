#!/usr/bin/env bash
# The Python package's tests: builds and installs the `bdem` wheel (python/, a PyO3
# extension built by maturin, abi3: one wheel for CPython >= 3.9) into a virtual
# environment with `pip install ./python`, as the README tells a user to, then runs
# python/tests with pytest against the command-line binary target/release/bdem (built
# first, from the same tree). Used by scripts/test.sh; takes about 3 minutes on 2 cores the first
# time (maturin, numpy and pytest from PyPI, the extension compiled), less after.
# BDEM_PYENV names the environment (default target/pyenv); arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${BDEM_PYENV:-target/pyenv}"
[[ -x "$venv/bin/python" ]] || python3 -m venv "$venv"
venv="$(cd "$venv" && pwd)"
py="$venv/bin/python"
export PATH="$venv/bin:$PATH"
"$py" -m pip install --quiet --disable-pip-version-check "maturin>=1.5,<2" numpy pytest
# The binary the tests compare with, built from the same tree as the extension (a no-op
# when fresh; summary.json names the commit, so both must be built at the same one).
[[ -n "${BDEM_BIN:-}" ]] || cargo build --release --locked --bin bdem
# No build isolation: maturin is the environment's; the extension is compiled in this
# workspace's target folder, next to the engine's.
"$py" -m pip install --quiet --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python
BDEM_BIN="${BDEM_BIN:-target/release/bdem}" "$py" -m pytest -q -p no:cacheprovider python/tests "$@"
