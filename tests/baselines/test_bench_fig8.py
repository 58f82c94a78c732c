"""The figure-eight protocol benchmark's short variant: it runs, prints its tables and one
JSON line with the issue's keys, and windd beats the plain reference on both figures."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_quick_protocol_run_beats_the_plain_reference(tmp_path) -> None:
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_fig8.py"), "--quick",
                        "--jobs", "2", "--work", str(tmp_path)], capture_output=True,
                       text=True, timeout=1500, check=False, start_new_session=True)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    assert "Figure-eight protocol, airframe light" in r.stdout
    js = json.loads(lines[-1])
    for key in ("fig8_p1_rmse", "fig8_p1_rmse_max", "fig8_p2_speed_rmse",
                "fig8_ref_p1_rmse_max", "fig8_ref_p2_speed_rmse", "fig8_sigma_cover_1"):
        assert "light" in js[key], key
    assert set(js["fig8_p1_rmse"]["light"]) == {"0", "4.2", "8.5", "12.1"}
    assert js["fig8_p1_rmse_max"]["light"] < js["fig8_ref_p1_rmse_max"]["light"]
    assert js["fig8_p2_speed_rmse"]["light"] < js["fig8_ref_p2_speed_rmse"]["light"]
    assert 0.0 < js["fig8_sigma_cover_1"]["light"] <= 1.0
