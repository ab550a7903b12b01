"""Shared helpers: the repository's designs and the freepitch command line to compare against."""

import csv
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DESIGNS = ROOT / "designs"


def cli_binary() -> Path:
    return Path(os.environ.get("FREEPITCH_BIN", ROOT / "target" / "release" / "freepitch"))


@pytest.fixture(scope="session")
def cli():
    """Runs the freepitch CLI (built by `cargo build --release` or `cargo test --release`)."""
    exe = cli_binary()
    if not exe.exists():
        pytest.fail(f"{exe}: no freepitch binary; run `cargo build --release` first (or set FREEPITCH_BIN)")

    def run(*args):
        done = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
        assert done.returncode == 0, done.stderr
        return done

    return run


def read_csv(path):
    """A CSV as {column: list of str}."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[i] for r in rows[1:]] for i, name in enumerate(rows[0])}
