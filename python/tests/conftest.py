"""Shared helpers: the repository's files and the command line the results are compared
with (``CLUTCHWORK_CLI``, which scripts/test-python sets; else target/debug/clutchwork)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
GOOD = ROOT / "tests" / "data" / "good"
BAD = ROOT / "tests" / "data" / "bad"
MODELS = ROOT / "models" / "data" / "models"


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the command line, from the repository's root."""
    exe = os.environ.get("CLUTCHWORK_CLI", str(ROOT / "target" / "debug" / "clutchwork"))
    done = subprocess.run([exe, *map(str, args)], cwd=ROOT, capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError(f"clutchwork {' '.join(map(str, args))} failed:\n{done.stderr}")
    return done


def cli_simulate(path: Path, out: Path, *set_args: str) -> dict:
    """The command line's `simulate --format json` result of a file."""
    sets = [a for s in set_args for a in ("--set", s)]
    cli("simulate", path, "--format", "json", "--out", out, *sets)
    return json.loads((out / "results.json").read_text())


def same_bits(a, b) -> bool:
    """Whether two float arrays are equal to the bit (NaN included)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and bool(np.all(a.view(np.uint64) == b.view(np.uint64)))


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "out"
