"""Hostile and careless inputs to the commands and the files they read: each one line naming what is wrong,
exit 2, never a traceback, a hang or an overwritten file (the rest of this is in test_hardening_cli.py)."""

import subprocess
import sys

import pytest

from monitor.errors import ScenarioError
from monitor.physics.accelerometers import parse_layout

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
