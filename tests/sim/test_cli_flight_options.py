"""``windd sim --flight N --controller NAME --airframe light`` and what ``--list`` shows."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from windd.cli import main
from windd.sim.controllers import CONTROLLERS


def test_list_shows_airframes_and_controllers(capsys) -> None:
    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out
    assert "light" in out and "fig8-fan-12.1" in out
    for name in CONTROLLERS:
        assert name in out


def test_flight_and_controller_reach_the_flight(tmp_path: Path, capsys) -> None:
    runs = {}
    for tag, extra in (("a", []), ("b", ["--flight", "1"]), ("c", ["--controller", "stiff"]),
                       ("a2", [])):
        out = tmp_path / tag
        assert main(["sim", "fig8-fan-4.2", "--airframe", "light", "--duration", "2",
                     "--out", str(out), *extra]) == 0
        summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert summary["mocap_rows"] > 90
        runs[tag] = np.loadtxt(out / "flight.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(runs["a"], runs["a2"])  # same key, same flight
    assert not np.array_equal(runs["a"][:, 5:8], runs["b"][:, 5:8])
    assert not np.array_equal(runs["a"][:, 8], runs["c"][:, 8])


@pytest.mark.parametrize("bad", [["--controller", "nope"], ["--flight", "-1"]])
def test_bad_flight_options_are_usage_errors(tmp_path: Path, bad: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sim", "indoor-hover", "--out", str(tmp_path), *bad])
    assert exc.value.code == 2
