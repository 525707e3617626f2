"""Hostile and careless inputs to the commands and the files they read: each one line naming what is wrong,
exit 2, never a traceback, a hang or an overwritten file (the rest of this is in test_hardening_cli.py)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.errors import ScenarioError
from monitor.physics.accelerometers import parse_layout

ROOT = Path(__file__).parent.parent
KB65 = ROOT / "recordings" / "paper-kb65.mcap"

SENSORS = '[[sensor]]\nname = "a"\nposition = [2.2, 0.2, 1.5]\n[[sensor]]\nname = "b"\nposition = [2.2, 0.2, -1.5]\n'


def cli(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=timeout)


def one_line_error(proc: subprocess.CompletedProcess, *names: str, code: int = 2) -> str:
    err = proc.stderr.strip()
    assert proc.returncode == code, proc.stderr
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    for name in names:
        assert name in err, (name, err)
    return err


@pytest.mark.parametrize("line,named", [
    ('fault = "gain:1.2.3"', "fault"), ('fault = "gain:..."', "fault"), ('fault = "drift:."', "fault"),
    ('fault = "gain:1e9"', "fault"), ('fault = "drift:-500"', "fault"),
    ("position = [1e308, 0, 0]", "position"), ("sensitivity = [0, 1, 1]", "sensitivity"),
    ("sensitivity = [-1, 1, 1]", "sensitivity"), ("offset = [1e308, 0, 0]", "offset")])
def test_a_layout_value_the_simulation_cannot_use_is_refused_naming_the_sensor_and_key(line, named):
    position = "" if line.startswith("position") else "position = [-2.2, 0.2, 1.5]\n"
    with pytest.raises(ScenarioError, match=rf"lay.toml: sensor 'c': {named} must"):
        parse_layout(f'{SENSORS}[[sensor]]\nname = "c"\n{position}{line}\n', "lay.toml")


def test_layout_faults_and_values_in_range_still_parse():
    text = SENSORS + ('[[sensor]]\nname = "c"\nposition = [-2.2, 0.2, 1.5]\nfault = "drift:-.3"\n'
                      'sensitivity = [0.5, 2, 1]\noffset = [-1000, 0, 1000]\n'
                      '[[sensor]]\nname = "d"\nposition = [-50, 50, 0]\nfault = "gain:100"\n')
    assert [s.fault for s in parse_layout(text).sensors] == ["", "", "drift:-.3", "gain:100"]


def test_simulate_with_a_malformed_gain_fault_is_one_line_not_a_traceback(tmp_path):
    layout, out = tmp_path / "lay.toml", tmp_path / "x.mcap"
    layout.write_text(SENSORS + '[[sensor]]\nname = "c"\nposition = [-2.2, 0.2, 1.5]\nfault = "gain:1.2.3"\n')
    one_line_error(cli("monitor", "simulate", "--duration", "1", "--accel", str(layout), "--out", str(out)),
                   str(layout), "'c'", "gain:1.2.3")
    assert not out.exists()


# files that are not files: a FIFO (no writer: reading it would wait for ever), a folder, binary text -----------

@pytest.fixture()
def fifo(tmp_path) -> Path:
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


def test_a_fifo_given_for_any_input_file_is_one_line_not_a_hang(tmp_path, fifo):
    out = str(tmp_path / "x.mcap")
    for argv, named in ((["replay", str(fifo)], "not a regular file"),
                        (["replay", str(KB65), "--config", str(fifo)], "not a regular file"),
                        (["replay", "tune", str(fifo)], "not a regular file"),
                        (["monitor", "simulate", "--duration", "1", "--out", out, "--accel", str(fifo)], "--accel"),
                        (["monitor", "simulate", "--duration", "1", "--out", out, "--fleet", str(fifo)], "--fleet"),
                        (["monitor", "simulate", "--duration", "1", "--out", out, "--screen-params", str(fifo)],
                         "screen file")):
        one_line_error(cli(*argv, timeout=30), str(fifo), named)


def test_a_binary_screen_file_is_one_line_not_a_traceback(tmp_path):
    params = tmp_path / "screen.toml"
    params.write_bytes(b"\xff\xfe[screen]\n")
    one_line_error(cli("monitor", "simulate", "--duration", "1", "--out", str(tmp_path / "x.mcap"),
                       "--screen-params", str(params)), str(params), "UTF-8")
    one_line_error(cli("monitor", "paper", "--screen-params", str(tmp_path)), str(tmp_path), "directory")
