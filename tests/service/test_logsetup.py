"""The daemon's logging: by default it writes to whatever stderr is at each line."""

from __future__ import annotations

import io
import json
import sys

from windd.service.logsetup import get_logger, setup_logging


def test_default_stream_follows_stderr_even_after_the_first_one_closes(monkeypatch) -> None:
    first, second = io.StringIO(), io.StringIO()
    monkeypatch.setattr(sys, "stderr", first)
    setup_logging("info", "json")
    get_logger().info("one")
    first.close()                       # e.g. a test runner's capture of an earlier test
    monkeypatch.setattr(sys, "stderr", second)
    get_logger().info("two", k=1)
    line = json.loads(second.getvalue().strip())
    assert line["event"] == "two" and line["k"] == 1 and line["level"] == "info"
    setup_logging("info", "json")          # back to the default for later tests


def test_an_explicit_stream_is_kept(monkeypatch) -> None:
    buf = io.StringIO()
    setup_logging("warning", "json", stream=buf)
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    get_logger().info("quiet")
    get_logger().warning("loud")
    assert [json.loads(x)["event"] for x in buf.getvalue().splitlines()] == ["loud"]
    setup_logging("info", "json")          # back to the default for later tests
