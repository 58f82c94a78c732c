"""tools/offset_prior_sweep.py: its pooled figures mean what its docstring says, a bad
option is a usage error naming it, and the stated repeatability reaches the vehicle file;
bench_fig8's motion-capture file replaces the airframe's uncertainty with the lab's."""

import math
from pathlib import Path

import numpy as np
import offset_prior_sweep as sweep
import pytest
import yaml
from accuracy_flights import VEHICLES, stated_imu_vehicle
from bench_fig8 import mocap_vehicle

from windd.config import load_vehicle


def test_pooled_figures() -> None:
    # errors (M, 2) and σ per axis: one flight's ticks all at |e| = √2·0.09 (inside ±1σ
    # for σ = 0.1), another's at 3√2·0.1 (beyond ±2σ)
    e1 = np.full((30, 2), 0.09)
    e2 = np.full((10, 2), 0.3)
    s = [np.full(30, 0.1), np.full(10, 0.1)]
    low = [{"speed_rmse": 0.2, "n": 30}, {"speed_rmse": 0.4, "n": 10},
           {"speed_rmse": math.nan, "n": 0}]
    r = sweep.pooled([e1, e2], s, low)
    assert r["n"] == 40
    assert r["err"] == pytest.approx(math.sqrt((30 * 0.0081 + 10 * 0.09) / 40))
    assert r["sigma"] == pytest.approx(0.1)
    assert r["cover_1"] == pytest.approx(0.75) and r["cover_2"] == pytest.approx(0.75)
    assert r["low_wind"] == pytest.approx(math.sqrt((30 * 0.04 + 10 * 0.16) / 40))
    assert "low_wind" not in sweep.pooled([e1], s[:1], [])


@pytest.mark.parametrize("args, says", [
    (["--stated-mg", "1.5,x"], "--stated-mg: expected comma-separated numbers"),
    (["--stated-mg", "-1"], "--stated-mg: expected finite values"),
    (["--stated-mg", "nan"], "--stated-mg: expected finite values"),
    (["--imus", "good"], "--imus: choose from"),
    (["--airframes", "nope"], "--airframes: nope not among"),
    ([], "--work: no seed* directories"),
])
def test_bad_options_are_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture, args,
                                      says: str) -> None:
    with pytest.raises(SystemExit) as ex:
        sweep.main(["--work", str(tmp_path), *args])
    assert ex.value.code == 2
    assert says in capsys.readouterr().err.splitlines()[-1]


def test_the_stated_repeatability_reaches_the_vehicle_file(tmp_path: Path) -> None:
    p = stated_imu_vehicle(VEHICLES["light"], tmp_path / "v.yaml", 4 * sweep.MG_M_S2)
    v = load_vehicle(p)
    assert v.uncertainty.accel_repeat_m_s2 == pytest.approx(0.0392266)
    assert v.name == load_vehicle(VEHICLES["light"]).name


def test_the_motion_capture_file_has_the_labs_uncertainty_only(tmp_path: Path) -> None:
    for af in ("m300", "light", "small"):
        text = mocap_vehicle(af, tmp_path).read_text()
        assert text.count("uncertainty:") == 1, af
        u = yaml.safe_load(text)["uncertainty"]
        assert u["accel_repeat_m_s2"] == 0.0 and u["level_error_deg"] == 0.01, af
        assert load_vehicle(tmp_path / f"vehicle-{af}-mocap.yaml").thrust.source == "thrust"
