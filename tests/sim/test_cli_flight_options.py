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


def _mean_accel(tlog: Path) -> np.ndarray:
    from windd.mavlink.dialect import connect

    m = connect(str(tlog))
    rows = []
    while (msg := m.recv_match(type="HIGHRES_IMU")) is not None:
        rows.append((msg.xacc, msg.yacc, msg.zacc))
    return np.mean(rows, axis=0)


def test_accel_repeat_reaches_the_accelerometer(tmp_path: Path, capsys) -> None:
    """``--accel-repeat-mg`` sets the per-flight accelerometer offset: 0 and 40 mg on the
    same flight differ in the logged specific force by the offset, the airframe's own (no
    flag) is neither."""
    means = {}
    for tag, extra in (("own", []), ("zero", ["--accel-repeat-mg", "0"]),
                       ("poor", ["--accel-repeat-mg", "40"])):
        assert main(["sim", "indoor-hover", "--duration", "3", "--out", str(tmp_path / tag),
                     *extra]) == 0
        capsys.readouterr()
        means[tag] = _mean_accel(tmp_path / tag / "flight.tlog")
    assert np.abs(means["poor"] - means["zero"]).max() > 0.1  # 40 mg ≈ 0.39 m/s² per axis
    assert not np.allclose(means["own"], means["zero"], atol=1e-4)


@pytest.mark.parametrize("value", ["-1", "nan"])
def test_a_bad_accel_repeat_is_a_usage_error_naming_the_flag(tmp_path: Path, capsys,
                                                               value: str) -> None:
    assert main(["sim", "indoor-hover", "--out", str(tmp_path), "--accel-repeat-mg",
                 value]) == 2
    assert "--accel-repeat-mg" in capsys.readouterr().err
