"""tools/vertical_error_sources.py: the disc flow is the horizontal airflow along the tilted
body z axis, the regression recovers known coefficients, ticks without an attitude drop
out, and a bad option is a usage error naming it."""

from pathlib import Path

import numpy as np
import pytest
import vertical_error_sources as ves
from scipy.spatial.transform import Rotation


def test_disc_flow_is_the_horizontal_airflow_along_the_body_z_axis() -> None:
    rng = np.random.default_rng(3)
    rot = Rotation.from_euler("xyz", rng.uniform(-0.3, 0.3, (50, 3)))   # body → NED
    q = rot.as_quat(scalar_first=True)
    air = rng.normal(0.0, 4.0, (50, 3))
    zb = rot.apply([0.0, 0.0, 1.0])
    assert ves.disc_flow(q, air) == pytest.approx(air[:, 0] * zb[:, 0] + air[:, 1] * zb[:, 1])
    # pitched 10° nose down into a 5 m/s head-on airflow (air moving south past a vehicle
    # facing north): it crosses the disc downward, as in a climb, +5 sin 10° along body z
    nose_down = Rotation.from_euler("y", -10.0, degrees=True).as_quat(scalar_first=True)
    got = ves.disc_flow(nose_down[None], np.array([[-5.0, 0.0, 0.0]]))
    assert got[0] == pytest.approx(5.0 * np.sin(np.radians(10.0)))
    assert np.isnan(ves.disc_flow(np.zeros((1, 4)), air[:1])[0])


def test_error_sources_recovers_the_coefficients() -> None:
    rng = np.random.default_rng(5)
    n = 4000
    a_z, disc = rng.normal(0, 0.3, n), rng.normal(0, 0.4, n)
    ez = 0.1 - 0.5 * a_z + 0.6 * disc + rng.normal(0, 0.05, n)
    sigma = np.full(n, 0.2)
    disc[:10] = np.nan                                  # no attitude: left out
    r = ves.error_sources(ez, a_z, disc, sigma)
    assert r["n"] == n - 10
    assert r["coef"]["const"] == pytest.approx(0.1, abs=0.01)
    assert r["coef"]["a_z"] == pytest.approx(-0.5, abs=0.01)
    assert r["coef"]["disc"] == pytest.approx(0.6, abs=0.01)
    assert r["residual"] == pytest.approx(0.05, rel=0.05)
    assert r["corr"]["disc"] > 0.5 > 0 > r["corr"]["a_z"]
    assert r["sigma"] == pytest.approx(0.2)
    assert 0 < r["cover_1"] < r["cover_2"] <= 1


@pytest.mark.parametrize("args, says", [
    (["--airframes", "nope"], "--airframes: nope not among"),
    (["--scenarios", "outdoors,outdoor-hover"], "--scenarios: outdoors not among"),
    ([], "--work: no seed* directories"),
])
def test_bad_options_are_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture,
                                      args: list[str], says: str) -> None:
    with pytest.raises(SystemExit) as ex:
        ves.main(["--work", str(tmp_path), *args])
    assert ex.value.code == 2
    assert says in capsys.readouterr().err.splitlines()[-1]


@pytest.mark.parametrize("args, says", [
    (["--seeds", "0,x"], "--seeds: expected comma-separated integers, got '0,x'"),
    (["--seeds", "0,1"], "--model: no model.npz in"),
    (["--model", "model-ned.npz"], "--model: no model-ned.npz in"),
])
def test_a_seed_or_model_that_is_not_there_is_a_usage_error(
        tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str], says: str) -> None:
    (tmp_path / "seed0").mkdir()
    (tmp_path / "seed0" / "model.npz").write_bytes(b"")
    with pytest.raises(SystemExit) as ex:
        ves.main(["--work", str(tmp_path), "--airframes", "m300", *args])
    assert ex.value.code == 2
    assert says in capsys.readouterr().err.splitlines()[-1]
