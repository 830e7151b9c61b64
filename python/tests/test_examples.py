"""The package's example runs (one episode per policy)."""

import subprocess
import sys

from conftest import REPO


def test_the_reach_target_example_runs_and_the_reference_settles():
    out = subprocess.run(
        [sys.executable, str(REPO / "python" / "examples" / "reach_target.py"), "--episodes", "1"],
        capture_output=True, text=True, check=True, cwd=REPO / "python" / "tests",
    )
    lines = out.stdout.splitlines()
    assert lines[0].split()[0] == "policy" and len(lines) == 4
    neural = lines[3].split()
    assert float(neural[-2]) < 2.0 and neural[-1] == "0"  # settled within 2 mm, no fault
