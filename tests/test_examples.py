"""The examples run as written."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("script, args, expect", [
    ("quickstart_env.py", ["--seed", "1"], ("miss",)),
    ("custom_controller.py", ["--drops", "4"], ("CEP50",)),
    # The whole identification campaign: minutes on a busy 2-core machine, so it runs in the slow tier. Its honest
    # answers are the hidden column, or no claim with the residual reported unexplained (since session 34 it reads
    # the broad column as k_CD0 at its bound and says so; README); a wrong library name or "all explained" fails.
    pytest.param("sysid_loop.py", ["--out", "{tmp}"],
                 ("found: vertical_air", "found: nothing\nunexplained residual: True"), marks=pytest.mark.slow),
])
def test_example_runs(script, args, expect, tmp_path):
    args = [a.format(tmp=tmp_path / "out") for a in args]
    r = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                       timeout=3600)  # a guard against a hang, not a speed test
    assert r.returncode == 0, r.stderr
    assert any(e in r.stdout for e in expect), r.stdout
