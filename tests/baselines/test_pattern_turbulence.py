"""tools/pattern_turbulence.py: the per-leg truth it compares against, and its refusal to run
without a benchmark directory."""

from pathlib import Path

import numpy as np
import pattern_turbulence as pt


def test_leg_truth_averages_each_segment(tmp_path: Path) -> None:
    t = np.arange(0.0, 10.0, 0.5)
    wind_n = np.where(t < 5, 1.0, 3.0)
    rows = np.c_[t, wind_n, -wind_n, 0 * t, wind_n - 2.0, -wind_n, 0 * t]
    path = tmp_path / "truth.csv"
    np.savetxt(path, rows, delimiter=",", comments="",
               header="time_s,wind_n,wind_e,wind_d,ar_n,ar_e,ar_d")
    wind, air = pt.leg_truth(path, np.array([0.0, 6.0]), np.array([4.5, 9.5]))
    np.testing.assert_allclose(wind, [[1.0, -1.0], [3.0, -3.0]])
    np.testing.assert_allclose(air, [[-1.0, -1.0], [1.0, -3.0]])


def test_refuses_a_directory_without_the_benchmarks_flights(tmp_path: Path, capsys) -> None:
    assert pt.main(["--work", str(tmp_path), "--seeds", "2"]) == 2
    err = capsys.readouterr().err
    assert "pattern-steady-wind/flight.tlog" in err and "bench_accuracy.py" in err


def test_fast_passes_reuse_the_benchmarks_first_pass(tmp_path: Path) -> None:
    assert pt.fast_pass_dir(tmp_path, 2, 1) == tmp_path / "seed2" / "pattern-steady-wind-fast"
    assert pt.fast_pass_dir(tmp_path, 2, 3) == tmp_path / "seed2" / "pattern-steady-wind-fast3"
    assert [pt.pass_row(k) for k in (1, 2)] == ["pattern + 1 fast pass",
                                                "pattern + 2 fast passes"]
