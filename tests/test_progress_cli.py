"""Progress lines as a user sees them: on a terminal (a real pty) with the file name and the time left,
never when standard error is a pipe."""

import os
import pty
import select
import subprocess
import sys
import time

import pytest

BAR = "%, "  # "... 33.3 %, 2 s left": the bar's percentage followed by the estimate


def run_in_pty(args: list[str], timeout: float = 120) -> tuple[str, int]:
    """Run ``python args...`` with a pseudo-terminal as its standard input, output and error."""
    pid, fd = pty.fork()
    if pid == 0:  # the child: exec at once
        os.execv(sys.executable, [sys.executable, *args])
    out, end = b"", time.monotonic() + timeout
    while time.monotonic() < end:
        if select.select([fd], [], [], 1.0)[0]:
            try:
                data = os.read(fd, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            out += data
    os.close(fd)
    _, status = os.waitpid(pid, 0)
    return out.decode(errors="replace"), os.waitstatus_to_exitcode(status)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    for name, extra in (("healthy", []), ("faulty", ["--fault", "B:0.6", "--onset", "12", "--screen", "f"])):
        subprocess.run([sys.executable, "-m", "monitor", "simulate", "--out", str(d / f"{name}.mcap"),
                        "--duration", "30", *extra], check=True, capture_output=True, timeout=120)
    return d


def test_simulate_out_shows_progress_with_file_name_and_eta_on_a_terminal(tmp_path):
    out, rc = run_in_pty(["-m", "monitor", "simulate", "--out", str(tmp_path / "s.mcap"), "--duration", "30"])
    assert rc == 0, out
    assert "simulate s.mcap [" in out and "left" in out and "100.0 %, took" in out
    assert out.rstrip().endswith("wrote 300 blocks of 1 screen(s) to " + str(tmp_path / "s.mcap"))


def test_simulate_out_into_a_pipe_prints_no_progress(tmp_path):
    got = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--out", str(tmp_path / "s.mcap"),
                          "--duration", "30"], capture_output=True, text=True, timeout=120)
    assert got.returncode == 0 and got.stderr == f"wrote 300 blocks of 1 screen(s) to {tmp_path / 's.mcap'}\n"


def test_replay_progress_names_each_file_on_a_terminal_only(recordings):
    files = [str(recordings / "healthy.mcap"), str(recordings / "faulty.mcap")]
    out, rc = run_in_pty(["-m", "replay", *files])
    assert rc == 0, out
    assert "replay healthy.mcap [" in out and "replay faulty.mcap [" in out and "100.0 %, took" in out
    piped = subprocess.run([sys.executable, "-m", "replay", *files], capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0 and BAR not in piped.stderr and "\r" not in piped.stderr + piped.stdout
    quiet, _ = run_in_pty(["-m", "replay", "--quiet", *files])
    assert "replay healthy.mcap [" not in quiet


def test_tune_shows_progress_on_a_terminal(recordings, tmp_path):
    args = ["-m", "replay", "tune", str(recordings), "--out", str(tmp_path / "t.toml"), "--png", str(tmp_path / "t.png")]
    out, rc = run_in_pty(args)
    assert rc == 0, out
    assert "tune " in out and ".mcap [" in out and "100.0 %, took" in out
    piped = subprocess.run([sys.executable, *args, "--force"], capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0 and BAR not in piped.stderr


def test_evaluate_shows_progress_with_eta_on_a_terminal():
    out, rc = run_in_pty(["-m", "monitor", "evaluate", "--quick", "--jobs", "1"], timeout=300)
    assert rc == 0, out
    assert "evaluate: cases [" in out and "left" in out and "100.0 %, took" in out
