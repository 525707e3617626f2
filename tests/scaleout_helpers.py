"""Subprocesses for the scale-out tests: ``monitor router`` and daemons that connect to it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

import zenoh

from monitor.apps.status import ask_status
from monitor.live.transport import free_port, loopback


class Proc:
    """A ``python -m monitor ...`` subprocess whose standard error lines are kept as they come."""

    started: list["Proc"] = []  # every one, so that a failed test leaves none running (kill_leftovers)

    def __init__(self, *args: str):
        Proc.started.append(self)
        self.proc = subprocess.Popen([sys.executable, "-m", "monitor", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)

    def wait_for(self, text: str, timeout: float = 30.0) -> str:
        """The first line holding ``text`` (raises with the log when none comes in time)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            hit = next((line for line in list(self.lines) if text in line), None)
            if hit is not None:
                return hit
            if self.proc.poll() is not None and not any(text in line for line in self.lines):
                break
            time.sleep(0.05)
        raise AssertionError(f"no line with {text!r}:\n" + "".join(self.lines))

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                return self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.proc.wait(10)


def kill_leftovers() -> None:
    """Kill the processes a test started and did not stop (it failed half-way)."""
    while Proc.started:
        p = Proc.started.pop()
        if p.proc.poll() is None:
            p.kill()


@contextmanager
def router():
    """``monitor router`` on a free loopback port; yields its endpoint."""
    endpoint = loopback(free_port())
    r = Proc("router", "--listen", endpoint)
    try:
        r.wait_for("listening on")
        yield endpoint
    finally:
        assert r.stop() == 0, "".join(r.lines)


def monitor_daemon(endpoint: str, record_dir, *extra: str) -> Proc:
    """``monitor run`` in client mode behind the router at ``endpoint``, once it monitors."""
    d = Proc("run", "--mode", "client", "--connect", endpoint, "--record-dir", str(record_dir),
             "--summary-every", "3600", *extra)
    d.wait_for("monitoring")
    return d


def statuses(session: zenoh.Session, key_expr: str = "screens/*/status") -> list[dict]:
    """Every reply, as ``monitor status`` asks (no consolidation: one per key would hide a screen two daemons
    answer for)."""
    return [json.loads(r) for r in ask_status(session, key_expr, 5.0)[0]]
