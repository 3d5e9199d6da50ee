"""Shared fixtures: the repository root and the `bdem` command-line binary the Python
results are compared with (BDEM_BIN, default target/release/bdem, built by
scripts/test.sh before these tests run)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli(root):
    binary = Path(os.environ.get("BDEM_BIN", root / "target" / "release" / "bdem"))
    if not binary.is_absolute():
        binary = root / binary
    assert binary.is_file(), f"the bdem binary {binary} is needed (cargo build --release)"

    def run(*args, check=True):
        p = subprocess.run([str(binary), *map(str, args)], cwd=root, capture_output=True, text=True)
        if check:
            assert p.returncode == 0, p.stderr
        return p

    return run
