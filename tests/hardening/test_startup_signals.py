"""SIGTERM or SIGINT while the daemon is still starting (loading its files) exits 0, as it
does once running — not 143/130 from the default action."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.service.harness import ROOT, VEHICLE


def _opened_by_the_daemon(fifo, p) -> int | None:
    """A writer's non-blocking open of the FIFO succeeds once a reader (the daemon, loading
    its model) has it open; returns the write end, or None if the daemon exited first."""
    while p.poll() is None:
        try:
            return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:  # ENXIO: no reader yet
            time.sleep(0.02)
    return None


@pytest.mark.timeout(300)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_during_start_up_exits_0(tmp_path, sig):
    fifo = tmp_path / "model.npz"
    os.mkfifo(fifo)  # reading it blocks: the daemon stays in start-up, loading its model
    cfg = tmp_path / "windd.yaml"
    cfg.write_text(f"vehicle: {VEHICLE}\nmodel: {fifo}\nautopilot: {{url: 'tcp:127.0.0.1:9'}}\n"
                   "logging: {format: json}\n")
    p = subprocess.Popen([sys.executable, "-m", "windd", "run", "--config", str(cfg)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT,
                         start_new_session=True)
    fd = None
    try:
        fd = _opened_by_the_daemon(fifo, p)
        assert fd is not None, p.stderr.read() if p.stderr else ""
        p.send_signal(sig)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)
        if fd is not None:
            os.close(fd)
    assert p.returncode == 0, (p.returncode, err[-2000:])
    assert '"ready"' not in err
