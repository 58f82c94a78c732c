"""Truth files: parsing, interpolation, coverage and the errors bad files give."""

import numpy as np
import pytest

from windd.pipeline.errors import EX_DATAERR, TruthError
from windd.pipeline.truth import load_truth


def _write(path, text):
    path.write_text(text)
    return path


def test_still_is_zero_everywhere(tmp_path) -> None:
    t = load_truth("still")
    assert t.still
    assert (t.wind_at(np.array([0, 10**9])) == 0).all()
    t.require_cover(np.array([0, 10**12]), "any log")


def test_linear_truth_interpolates_exactly_and_ignores_extra_columns(tmp_path) -> None:
    rows = "\n".join(f"{s:.2f},{2 * s:.3f},{-s:.3f},0.5,{9.0}" for s in np.arange(10, 20, 0.5))
    p = _write(tmp_path / "t.csv", "# comment\ntime_s,wind_n,wind_e,wind_d,extra\n" + rows + "\n")
    t = load_truth(p)
    ticks = np.array([12_250_000, 15_010_000])
    w = t.wind_at(ticks)
    assert w[:, 0] == pytest.approx(2 * ticks / 1e6)
    assert w[:, 1] == pytest.approx(-ticks / 1e6)
    assert w[:, 2] == pytest.approx([0.5, 0.5])


def test_missing_columns_are_named(tmp_path) -> None:
    p = _write(tmp_path / "t.csv", "time_s,wind_n,wind_e\n1,0,0\n2,0,0\n")
    with pytest.raises(TruthError, match="wind_d") as ei:
        load_truth(p)
    assert ei.value.exit_code == EX_DATAERR


def test_missing_file_is_file_not_found(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="no such truth file"):
        load_truth(tmp_path / "nope.csv")


@pytest.mark.parametrize("body,msg", [
    ("1,0,0,0\n1,0,0,0\n", "not strictly increasing"),
    ("1,0,0,0\n2,nan,0,0\n", "non-finite"),
    ("1,0,0,0\n2,x,0,0\n", "unreadable"),
    ("1,0,0,0\n", "at least 2"),
])
def test_bad_values_are_refused(tmp_path, body, msg) -> None:
    p = _write(tmp_path / "t.csv", "time_s,wind_n,wind_e,wind_d\n" + body)
    with pytest.raises(TruthError, match=msg):
        load_truth(p)


def test_truth_not_covering_the_log_is_an_error_with_both_spans(tmp_path) -> None:
    rows = "\n".join(f"{s},1,0,0" for s in range(100, 110))
    t = load_truth(_write(tmp_path / "t.csv", "time_s,wind_n,wind_e,wind_d\n" + rows + "\n"))
    t.require_cover(np.array([99_000_000, 110_400_000]), "log")     # within 1.5 × spacing
    with pytest.raises(TruthError, match=r"covers 100\.00–109\.00 s but log runs 5\.00"):
        t.require_cover(np.array([5_000_000, 105_000_000]), "log")
    assert np.isnan(t.wind_at(np.array([5_000_000]))).all()
