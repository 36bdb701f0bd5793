"""The code passes ruff (the project's linter), when ruff is installed."""

import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff not installed")
def test_ruff_clean():
    root = Path(__file__).resolve().parent.parent
    r = subprocess.run(["ruff", "check", "."], cwd=root, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
