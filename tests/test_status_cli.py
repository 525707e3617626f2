"""``monitor status`` and ``monitor watch`` against a real daemon over Zenoh on loopback; watch in tmux."""

import json
import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid

import pytest

from monitor.live.publisher import stream
from monitor.live.transport import free_port, loopback
from monitor.physics.fleet import scenario_from
from monitor.physics.model import ScreenModel

from .zenoh_helpers import client, daemon, wait_until

# named so that sorting by name would put the healthy screen first
FLEET = [{"screen_id": "a-good", "duration_s": 30, "seed": 1},
         {"screen_id": "z-bad", "duration_s": 30, "seed": 2, "fault": "B:0.6"}]


def _cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "monitor", *args], capture_output=True, text=True, timeout=timeout)


def _alarmed(session) -> bool:
    replies = [json.loads(r.ok.payload.to_bytes()) for r in session.get("screens/z-bad/status", timeout=5) if r.ok]
    return any(a["level"] == "alarm" for r in replies for a in r["active_alerts"])


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """A daemon subprocess that has analysed a healthy and a faulty screen (alarm on z-bad)."""
    with daemon(tmp_path_factory.mktemp("rec")) as (port, proc, lines):
        with client(port) as s:
            stream(s, ScreenModel(), [scenario_from(f) for f in FLEET], speed=0)
            assert wait_until(lambda: _alarmed(s), 60), "".join(lines)
        yield loopback(port)


def _rows(text: str) -> list[list[str]]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("screen "))
    return [line.split() for line in lines[start + 1:] if line.split() and line.split()[0] in ("a-good", "z-bad")]


def test_status_table_worst_first_with_the_alarm(fleet):
    got = _cli("status", "--connect", fleet)
    assert got.returncode == 0, got.stderr
    rows = _rows(got.stdout)
    assert [r[0] for r in rows] == ["z-bad", "a-good"]
    bad, good = rows
    assert bad[1:3] == ["FAULTY", "B"] and "ALARM" in bad and 55 < float(bad[3]) < 65
    assert good[1] == "healthy" and good[-2:] == ["300", "0"]  # blocks, rejected
    assert "2 screens, 1 with an active alert" in got.stdout


def test_status_json_and_one_screen(fleet):
    got = _cli("status", "--json", "--connect", fleet)
    replies = [json.loads(line) for line in got.stdout.splitlines()]
    assert got.returncode == 0 and sorted(r["screen_id"] for r in replies) == ["a-good", "z-bad"]
    assert all(r["blocks"] == 300 and r["data_age_s"] >= 0 for r in replies)
    one = _cli("status", "z-bad", "--connect", fleet)
    assert [r[0] for r in _rows(one.stdout)] == ["z-bad"] and "1 screen," in one.stdout


def test_status_without_a_monitor_is_one_line_and_exit_1(fleet):
    nobody = _cli("status", "--connect", loopback(free_port()), "--timeout", "1")
    assert nobody.returncode == 1 and nobody.stdout == ""
    assert nobody.stderr.strip().splitlines() == [
        "error: no status on screens/*/status within 1 s: is the monitor running, and has it seen a screen?"]
    unseen = _cli("status", "nope", "--connect", fleet, "--timeout", "1")
    assert unseen.returncode == 1 and "has it seen screen nope?" in unseen.stderr


def test_watch_off_a_terminal_prints_one_table_per_interval(fleet):
    got = _cli("watch", "--connect", fleet, "--every", "0.5", "--duration", "1.6")
    assert got.returncode == 0, got.stderr
    tables = got.stdout.split("\n\n")
    assert len([t for t in tables if "screens/*/status at" in t]) >= 3
    assert "\x1b" not in got.stdout and all(_rows(t)[0][0] == "z-bad" for t in tables if t.strip())


def _tmux(sock: str, *args: str) -> str:
    return subprocess.run(["tmux", "-L", sock, *args], capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux not installed (.ci/run installs it)")
def test_watch_in_a_terminal_redraws_in_place_and_ends_on_ctrl_c(fleet):
    sock = f"vibscreen-{uuid.uuid4().hex[:8]}"
    watch = shlex.join([sys.executable, "-m", "monitor", "watch", "--connect", fleet, "--every", "0.5"])
    shell = f"{watch}; echo exit status $?; sleep 30"  # as a person's shell would show it
    subprocess.run(["tmux", "-L", sock, "-f", "/dev/null", "new-session", "-d", "-x", "130", "-y", "20",
                    "bash", "-c", shell], check=True, env=os.environ)
    try:
        frames: list[str] = []

        def redrawn() -> bool:
            frames.append(_tmux(sock, "capture-pane", "-p"))
            heads = {line for line in frames[-1].splitlines() if line.startswith("screens/*/status at")}
            return len(frames) > 1 and heads and frames[-1].split("\n")[0] != frames[0].split("\n")[0]

        assert wait_until(redrawn, 30), frames[-1:]
        screen = frames[-1]
        assert screen.count("screens/*/status at") == 1 and screen.count("screen  state") == 1  # cleared, not scrolled
        assert "(Ctrl-C ends)" in screen and [r[0] for r in _rows(screen)] == ["z-bad", "a-good"]
        assert "ALARM B" in screen
        _tmux(sock, "send-keys", "C-c")
        assert wait_until(lambda: "exit status" in _tmux(sock, "capture-pane", "-p"), 15)
        after = _tmux(sock, "capture-pane", "-p")
        assert "exit status 0" in after and "Traceback" not in after and "interrupted" not in after
    finally:
        subprocess.run(["tmux", "-L", sock, "kill-server"], capture_output=True)
