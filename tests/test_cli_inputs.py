"""Hostile and careless inputs to the commands and the files they read: each one line naming what is wrong,
exit 2, never a traceback, a hang or an overwritten file (the rest of this is in test_hardening_cli.py)."""

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.errors import ScenarioError
from monitor.live.transport import free_port, loopback
from monitor.physics.accelerometers import parse_layout

from .test_hardening_cli import cli, one_line_error

ROOT = Path(__file__).parent.parent
KB65 = ROOT / "recordings" / "paper-kb65.mcap"
GATEWAY = ROOT / "examples" / "daq_gateway.py"

SENSORS = '[[sensor]]\nname = "a"\nposition = [2.2, 0.2, 1.5]\n[[sensor]]\nname = "b"\nposition = [2.2, 0.2, -1.5]\n'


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


@pytest.mark.parametrize("argv", [
    ["monitor", "simulate", "--duration", "1", "--out="],  # was: published live instead
    ["replay", str(KB65), "--out="], ["replay", str(KB65), "--plot="],  # was: no output, exit 0
    ["replay", "commission", str(KB65), "--state-dir="],  # was: baselines written here
    ["monitor", "security-config", "--out="],  # was: certificates and passwords written here
    ["replay", str(KB65), "--config="], ["replay", ""]])
def test_an_empty_file_or_folder_name_is_refused_before_anything_runs(tmp_path, argv):
    proc = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    one_line_error(proc, "must be a file or folder name")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("option,value", [("--days", "99999999"), ("--host", "\u00e9"), ("--host", "a b"),
                                          ("--port", "0"), ("--screen", "a b")])
def test_security_config_refuses_bad_values_and_writes_nothing(tmp_path, option, value):
    out = tmp_path / "sec"
    err = one_line_error(cli("monitor", "security-config", "--out", str(out), option, value), option)
    assert repr(value) in err and not out.exists(), err  # --days 99999999 was an OverflowError, --host é a ValueError


def test_bench_refuses_live_only_options_without_live():
    one_line_error(cli("monitor", "bench", "--workers", "2", timeout=30), "--workers", "--live")


def test_connecting_to_port_0_or_non_ascii_digits_is_refused_not_waited_for():
    for endpoint in ("tcp/127.0.0.1:0", "tcp/127.0.0.1:\u0663\u0663"):  # was: 5 s, then "no status"
        one_line_error(cli("monitor", "status", "--connect", endpoint, timeout=30), "--connect", endpoint)


def test_demo_refuses_a_file_as_its_record_dir(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("data\n")
    one_line_error(cli("monitor", "demo", "--duration", "5", "--record-dir", str(taken)), "--record-dir", str(taken))
    assert taken.read_text() == "data\n"


def test_simulate_accel_says_it_publishes_accel_blocks():
    proc = cli("monitor", "simulate", "--accel", "corners", "--duration", "1", "--speed", "0",
               "--connect", loopback(free_port()))
    assert "screens/<id>/accel at" in proc.stderr.splitlines()[0], proc.stderr  # was: .../centroid


# the example gateway (examples/daq_gateway.py) --------------------------------------------------------------

def gateway(tmp_path: Path, capture: Path, *argv: str) -> subprocess.CompletedProcess:
    layout = tmp_path / "layout.toml"
    layout.write_text(SENSORS)
    return subprocess.run([sys.executable, str(GATEWAY), str(capture), "--layout", str(layout), "--speed", "0",
                           "--connect", loopback(free_port()), *argv], capture_output=True, text=True, timeout=30)


def wav(path: Path, channels: int, width: int, rate: int, frames: int) -> Path:
    """A PCM WAV header and ``frames`` zero frames, written by hand (``wave`` refuses 0 channels)."""
    fmt = struct.pack("<HHIIHH", 1, channels, rate, rate * channels * width, channels * width, 8 * width)
    data = bytes(channels * width * frames)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(data)) + data
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    return path


def test_the_gateway_refuses_bad_options_naming_them(tmp_path):
    capture = wav(tmp_path / "cap.wav", 6, 2, 1000, 300)
    for option, value in (("--fs", "nan"), ("--scale", "inf"), ("--speed", "-1"), ("--screen", "a b"),
                          ("--prefix", "a/*"), ("--block", "0"), ("--layout", "")):
        err = one_line_error(gateway(tmp_path, capture, option, value), option)
        assert repr(value) in err, err


HEADER = "t,a.ax,a.ay,a.az,b.ax,b.ay,b.az\n"


@pytest.mark.parametrize("name,body,named", [
    ("empty.csv", "", "no header"), ("header.csv", HEADER, "no samples"),
    ("nan.csv", HEADER + "0,1,2,3,nan,5,6\n", "nan or inf"), ("latin1.csv", "t,caf\xe9\n", "UTF-8")])
def test_the_gateway_refuses_a_csv_it_cannot_publish(tmp_path, name, body, named):
    capture = tmp_path / name
    capture.write_bytes(body.encode("latin-1"))
    one_line_error(gateway(tmp_path, capture, "--fs", "1000"), name, named)


@pytest.mark.parametrize("channels,width,rate,frames,named", [
    (0, 2, 1000, 0, "not a PCM WAV"), (6, 1, 1000, 100, "8-bit"), (6, 2, 0, 100, "0 Hz"), (6, 2, 1000, 0, "no samples"),
    (3, 2, 1000, 100, "3 channels")])
def test_the_gateway_refuses_a_wav_it_cannot_publish(tmp_path, channels, width, rate, frames, named):
    one_line_error(gateway(tmp_path, wav(tmp_path / "cap.wav", channels, width, rate, frames)), "cap.wav", named)


def test_the_gateway_publishes_a_wav_cut_short_up_to_its_last_whole_frame(tmp_path):
    capture = wav(tmp_path / "cap.wav", 6, 2, 1000, 250)
    capture.write_bytes(capture.read_bytes()[:-1])
    run = gateway(tmp_path, capture)
    assert run.returncode == 0 and "published 3 blocks" in run.stderr, run.stderr


def test_no_file_a_command_reads_is_ever_its_output_force_or_not(tmp_path):
    """Settings, fleet, layout and screen files are inputs as much as the recordings: never overwritten."""
    fleet, cfg = tmp_path / "fleet.toml", tmp_path / "cfg.toml"
    fleet.write_text('[[screen]]\nscreen_id = "a"\nduration_s = 5\n')
    cfg.write_text("[alerts]\nwarning = 0.9\n")
    kept = {p: p.read_bytes() for p in (fleet, cfg)}
    one_line_error(cli("monitor", "simulate", "--fleet", str(fleet), "--out", str(fleet), "--overwrite"),
                   "--out", "one of the inputs")
    one_line_error(cli("replay", str(KB65), "--config", str(cfg), "--out", str(cfg), "--force", "--quiet"),
                   "--out", "one of the inputs")
    one_line_error(cli("replay", "tune", str(KB65), "--config", str(cfg), "--out", str(cfg), "--force"),
                   "--out", "one of the inputs")
    assert {p: p.read_bytes() for p in kept} == kept
    plots = tmp_path / "plots"
    plots.mkdir()
    named = plots / "s1-health.png"  # a recording under a plot's name, in the --plot folder
    named.write_bytes(KB65.read_bytes())
    one_line_error(cli("replay", str(named), "--plot", str(plots), "--force", "--quiet"), "has a plot's name")
    assert named.read_bytes() == KB65.read_bytes()


def test_tune_checks_its_png_before_writing_anything(tmp_path):
    out = tmp_path / "tuned.toml"
    one_line_error(cli("replay", "tune", str(KB65), "--out", str(out), "--png", str(tmp_path / "plot")), "--png",
                   "PNG")
    assert not out.exists()
