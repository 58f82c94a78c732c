"""``systemd-analyze security`` rates systemd/windd.service at an exposure of 2.0 or lower.
Runs offline (no systemd running needed); skipped where the tool is not installed (Debian:
``apt-get install systemd``)."""

from __future__ import annotations

import re
import shutil

import pytest

from tests import subproc
from tests.service.harness import ROOT

UNIT = ROOT / "systemd" / "windd.service"
MAX_EXPOSURE = 2.0


def _analyze() -> str:
    tool = shutil.which("systemd-analyze")
    if tool is None:
        pytest.skip("systemd-analyze not installed (Debian package 'systemd')")
    p = subproc.run([tool, "security", "--offline=true", "--no-pager", str(UNIT)],
                    timeout=240)
    if "Overall exposure level" not in p.stdout:
        pytest.skip(f"systemd-analyze security --offline unsupported here: {p.stderr[-300:]}")
    return p.stdout


def test_exposure_at_most_2():
    out = _analyze()
    m = re.search(r"Overall exposure level for windd\.service: ([0-9.]+)", out)
    assert m, out[-500:]
    exposure = float(m.group(1))
    print(f"\nEXPOSURE {exposure}")
    assert exposure <= MAX_EXPOSURE


def test_unit_keeps_its_promises():
    text = UNIT.read_text()
    for line in ("Type=notify", "WatchdogSec=", "Restart=on-failure",
                 "RestartPreventExitStatus=78", "NoNewPrivileges=yes",
                 "ProtectSystem=strict", "StateDirectory=windd", "SupplementaryGroups=dialout"):
        assert line in text, line
