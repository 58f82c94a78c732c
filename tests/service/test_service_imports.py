"""The daemon's import graph stays small: importing windd.service.daemon loads nothing of
calibration, evaluation, the simulator or the overlay."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN = ("windd.calib", "windd.evaluation", "windd.sim", "windd.overlay")


def test_daemon_imports_no_calibration_evaluation_sim_or_overlay() -> None:
    code = ("import json, sys, windd.service.daemon; "
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('windd.'))))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    loaded = json.loads(res.stdout.strip().splitlines()[-1])
    assert "windd.service.daemon" in loaded
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert not bad, bad
