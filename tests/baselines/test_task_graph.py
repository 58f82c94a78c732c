"""tools/task_graph.py: jobs start after what they need, get its results, and failures stop
the run."""

import os

import pytest
from task_graph import Graph


def _value(x: int) -> int:
    return x


def _sum(needs: dict) -> int:
    return sum(needs.values())


def _pid() -> int:
    return os.getppid()


def _boom() -> None:
    raise RuntimeError("boom")


def test_a_job_gets_the_results_it_needs() -> None:
    g = Graph()
    g.add("a", _value, 2, priority=1)
    g.add("b", _value, 3)
    g.add("sum", _sum, needs=("a", "b"))
    g.add("parent", _pid)
    out = g.run(2)
    assert out == {"a": 2, "b": 3, "sum": 5, "parent": os.getpid()}
    assert set(g.timings) == set(out)
    assert g.timings["sum"][0] >= max(g.timings["a"][1], g.timings["b"][1]) - 1e-6
    assert Graph(dict(g.jobs)).run(0) == out  # at least one worker


def test_unknown_needs_and_duplicates_are_refused() -> None:
    g = Graph()
    g.add("a", _value, 1)
    with pytest.raises(ValueError, match="twice"):
        g.add("a", _value, 1)
    g.add("b", _sum, needs=("nope",))
    with pytest.raises(ValueError, match="unknown"):
        g.run(1)


def test_a_failing_job_stops_the_run() -> None:
    g = Graph()
    g.add("bad", _boom)
    g.add("after", _sum, needs=("bad",))
    with pytest.raises(RuntimeError, match="boom"):
        g.run(2)
