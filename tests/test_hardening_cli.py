"""The commands' inputs and outputs through the real command lines: every bad value one line naming the
option (or TOML key and file), exit 2; no output overwrites data; nothing usable exits 1."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from monitor.io.contract import key
from monitor.io.reader import RecordingReader
from monitor.io.recorder import Recorder
from monitor.live.transport import free_port, loopback

RECORDINGS = Path(__file__).parent.parent / "recordings"
KB65 = RECORDINGS / "paper-kb65.mcap"


def cli(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=timeout)


def one_line_error(proc: subprocess.CompletedProcess, *names: str, code: int = 2) -> str:
    """The command failed with ``code`` and one line naming each of ``names``."""
    err = proc.stderr.strip()
    assert proc.returncode == code, proc.stderr
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    for name in names:
        assert name in err, (name, err)
    return err


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def small(tmp_path) -> Path:
    """A short recording of one healthy screen (a copy: tests may try to overwrite it)."""
    out = tmp_path / "small.mcap"
    proc = cli("monitor", "simulate", "--out", str(out), "--duration", "14", "--t0", "1765000000")
    assert proc.returncode == 0, proc.stderr
    return out


# 1. never overwrite data ------------------------------------------------------------------------------------

def test_replay_refuses_its_own_input_as_output_even_with_force(small):
    before = digest(small)
    for extra in ([], ["--force"]):
        one_line_error(cli("replay", str(small), "--out", str(small), *extra), "--out", str(small))
    one_line_error(cli("replay", str(small), "--out", os.path.relpath(small), "--force"), "--out")
    assert digest(small) == before


def test_replay_out_refuses_an_existing_file_unless_force(small, tmp_path):
    out = tmp_path / "features.mcap"
    out.write_bytes(b"keep me")
    one_line_error(cli("replay", str(small), "--out", str(out)), "--out", str(out), "--force")
    assert out.read_bytes() == b"keep me"
    done = cli("replay", str(small), "--out", str(out), "--force")
    assert done.returncode == 0, done.stderr
    topics = {m.topic for m in RecordingReader(out)}
    assert topics == {"screens/s1/features"}
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_replay_plot_refuses_a_folder_with_earlier_plots_unless_force(small, tmp_path):
    plots = tmp_path / "plots"
    plots.mkdir()
    earlier = plots / "s1-health.png"
    earlier.write_bytes(b"an earlier plot")
    one_line_error(cli("replay", str(small), "--plot", str(plots)), "--plot", "--force")
    assert earlier.read_bytes() == b"an earlier plot"
    done = cli("replay", str(small), "--plot", str(plots), "--force")
    assert done.returncode == 0, done.stderr
    assert earlier.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # replaced by a real plot


def test_simulate_out_refuses_an_existing_file_unless_overwrite(tmp_path):
    out = tmp_path / "sim.mcap"
    out.write_bytes(b"keep me")
    one_line_error(cli("monitor", "simulate", "--out", str(out), "--duration", "1"), "--out", "--overwrite")
    assert out.read_bytes() == b"keep me"
    done = cli("monitor", "simulate", "--out", str(out), "--duration", "1", "--overwrite")
    assert done.returncode == 0, done.stderr
    assert sum(1 for _ in RecordingReader(out)) == 10


def test_tune_refuses_existing_outputs_and_its_inputs(tmp_path):
    toml, png = tmp_path / "t.toml", tmp_path / "t.png"
    toml.write_text("# mine\n")
    one_line_error(cli("replay", "tune", str(KB65), "--out", str(toml), "--png", str(png)), "--out", str(toml))
    assert toml.read_text() == "# mine\n" and not png.exists()
    png.write_bytes(b"mine")
    one_line_error(cli("replay", "tune", str(KB65), "--out", str(tmp_path / "new.toml"), "--png", str(png)),
                   "--png")
    assert png.read_bytes() == b"mine" and not (tmp_path / "new.toml").exists()
    copy = tmp_path / "kb65.mcap"
    copy.write_bytes(KB65.read_bytes())
    one_line_error(cli("replay", "tune", str(copy), "--out", str(copy), "--png", str(png), "--force"), "--out")
    assert digest(copy) == digest(KB65)


def test_an_atomic_recorder_never_leaves_a_half_file(tmp_path):
    out = tmp_path / "out.mcap"
    out.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with Recorder(out, atomic=True) as rec:
            rec.write(key("screens", "s1", "features"), 1765000000.0, b"{}")
            assert out.read_bytes() == b"old"  # the new file is elsewhere until closed
            raise RuntimeError("crash")
    assert out.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]
    with Recorder(out, atomic=True) as rec:
        rec.write(key("screens", "s1", "features"), 1765000000.0, b"{}")
    assert [m.topic for m in RecordingReader(out)] == ["screens/s1/features"]


def test_a_killed_simulate_leaves_no_file_under_the_final_name(tmp_path):
    out = tmp_path / "long.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "monitor", "simulate", "--out", str(out), "--duration", "3600"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not any(p.name.endswith(".part") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        assert proc.poll() is None, "simulate finished an hour in under a second?"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert not out.exists()
    assert [p for p in tmp_path.iterdir() if p.name.endswith(".part")]  # the partial file, under its own name


# 2. every setting range-checked -----------------------------------------------------------------------------

BAD_ALERTS = ["warning = -0.5", "warning = 0.5\nalarm = 0.9", "stale_after_s = nan", "on_delay_s = -100",
              "hysteresis = 0.5"]


@pytest.mark.parametrize("body,named", [(f"[alerts]\n{b}", b.split()[0] if "\n" not in b else "critical < alarm")
                                         for b in BAD_ALERTS] +
                         [("[pipeline]\nwindow_s = inf", "window_s"),
                          ("[decision]\nfrequency_tolerance = -1", "frequency_tolerance"),
                          ("[pipeline]\nwindow_s = 1e308", "window_s <= 600"),  # were tracebacks in the replay
                          ("[pipeline]\nkalman_bandwidth_hz = 1000", "kalman_bandwidth_hz <= 10"),
                          ("pipeline = 5", "[pipeline] table"),  # was: 'int' object is not iterable
                          ("[mounting.s1.a]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1e308]]", "rotation")])
def test_bad_settings_are_one_line_naming_the_key_and_file(tmp_path, body, named):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(body + "\n")
    one_line_error(cli("replay", str(KB65), "--config", str(cfg)), named, str(cfg))


def test_a_non_utf8_settings_file_is_one_line(tmp_path):
    cfg = tmp_path / "latin1.toml"
    cfg.write_bytes("[alerts]\n# caf\xe9\n".encode("latin-1"))
    one_line_error(cli("replay", str(KB65), "--config", str(cfg)), str(cfg), "UTF-8")


SIMULATE_BAD = [("--drive-hz", "0"), ("--drive-hz", "nan"), ("--drive-hz", "40"), ("--fs", "20"), ("--fs", "1e9"),
                ("--block", "0"), ("--duration", "nan"), ("--duration", "100000"), ("--speed", "-1"), ("--seed", "-1"),
                ("--t0", "-1"), ("--noise", "inf"), ("--mass", "-1"), ("--force", "0"), ("--screen", "a*b")]


@pytest.mark.parametrize("option,value", SIMULATE_BAD)
def test_simulate_refuses_out_of_range_values(tmp_path, option, value):
    out = tmp_path / "x.mcap"
    one_line_error(cli("monitor", "simulate", "--out", str(out), option, value), option)
    assert not out.exists()


def test_simulate_refuses_a_screen_id_twice_and_fleet_typos(tmp_path):
    out = tmp_path / "x.mcap"
    one_line_error(cli("monitor", "simulate", "--out", str(out), "--screen", "a", "--screen", "a"), "--screen", "a")
    fleet = tmp_path / "fleet.toml"
    for text, named in (('[default]\nduration_s = 5\n[[screen]]\nscreen_id = "a"', "default"),
                        ('[[screen]]\nscreen_id = "a"\nduration_s = "long"', "duration_s"),
                        ('[[screen]]\nscreen_id = "a"\n[[screen]]\nscreen_id = "b"\nseed = 1.5', "seed")):
        fleet.write_text(text + "\n")
        one_line_error(cli("monitor", "simulate", "--out", str(out), "--fleet", str(fleet)), named, str(fleet))
    assert not out.exists()


def test_a_scenario_option_beside_a_fleet_file_is_refused_even_at_its_default(tmp_path, capsys):
    """--duration 60 is the default: it was taken for not given and the fleet's 5 s silently won."""
    from monitor.apps.cli import main

    fleet, out = tmp_path / "fleet.toml", tmp_path / "x.mcap"
    fleet.write_text('[[screen]]\nscreen_id = "a"\nduration_s = 5\n')
    for given in (["--fault", "B:0.6"], ["--duration", "60"], ["--dur", "60"], ["--noise", "10"], ["--screen", "s1"]):
        assert main(["simulate", "--fleet", str(fleet), "--out", str(out), *given]) == 2
        err = capsys.readouterr().err
        assert f"error: {given[0] if given[0] != '--dur' else '--duration'} cannot be given with --fleet" in err
        assert not out.exists()
    assert main(["simulate", "--fleet", str(fleet), "--out", str(out), "--encoding", "protobuf", "--speed", "0",
                 "--prefix", "site/screens"]) == 0  # not scenario options (--speed is not --speed-wander)
    assert "wrote 50 blocks of 1 screen(s)" in capsys.readouterr().err


RUN_BAD = [("--rotate-mb", "0"), ("--rotate-min", "0"), ("--summary-every", "0"), ("--duration", "-1"),
           ("--log-level", "bogus"), ("--prefix", ""), ("--prefix", "a/*"), ("--prefix", "/screens"),
           ("--rotate-mb", "1e308"), ("--ring-mb", "1e308"), ("--max-queue-mb", "1e308"), ("--evict-after", "nan")]


@pytest.mark.parametrize("option,value", RUN_BAD)
def test_run_refuses_bad_options(tmp_path, option, value):
    proc = cli("monitor", "run", "--no-record", "--listen", loopback(free_port()), "--duration", "1", option, value)
    err = one_line_error(proc, option)
    assert repr(value).lower() in err.lower(), err  # the value, quoted (1e308, not the inf it became; '' too)


def test_run_checks_the_state_dir_before_the_first_block(tmp_path):
    state = tmp_path / "state"
    state.write_text("not a folder")
    started = time.monotonic()
    proc = cli("monitor", "run", "--no-record", "--listen", loopback(free_port()), "--duration", "5",
               "--state-dir", str(state))
    one_line_error(proc, "--state-dir", str(state))
    assert time.monotonic() - started < 5  # refused at once, not after running


def test_learn_without_state_dir_warns_once(tmp_path):
    cfg = tmp_path / "learn.toml"
    cfg.write_text('[pipeline]\nbaseline = "learn"\n')
    proc = cli("monitor", "run", "--no-record", "--listen", loopback(free_port()), "--duration", "0.5",
               "--config", str(cfg), "--log-level", "warning")
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "will not be kept" in line]
    assert len(warnings) == 1 and warnings[0].startswith("warning: ") and "--state-dir" in warnings[0]


def test_demo_and_evaluate_refuse_bad_speeds_and_counts():
    one_line_error(cli("monitor", "demo", "--speed", "0"), "--speed")
    one_line_error(cli("monitor", "evaluate", "--duration", "nan"), "--duration")
    one_line_error(cli("replay", "x.mcap", "--publish", "--speed", "-2"), "--speed")


# 3. exit codes: nothing usable, the same file twice ----------------------------------------------------------

def test_replay_of_a_header_only_file_or_one_without_centroid_channels_exits_1(small, tmp_path):
    empty, feats = tmp_path / "empty.mcap", tmp_path / "features.mcap"
    Recorder(empty).close()
    assert "centroid" in one_line_error(cli("replay", str(empty)), "nothing usable", str(empty), code=1)
    assert cli("replay", str(small), "--out", str(feats)).returncode == 0
    one_line_error(cli("replay", str(feats), "--json"), "nothing usable", code=1)


def test_replay_of_a_file_whose_every_block_is_rejected_exits_1(tmp_path):
    bad = tmp_path / "bad.mcap"
    with Recorder(bad) as rec:
        for seq in range(5):
            block = {"screen_id": "s1", "seq": seq, "t0": 1765000000.0 + seq / 10, "fs": 10.0,
                     **{c: [0.0] * 100 for c in ("x", "y", "z", "theta_x", "theta_y", "theta_z")}}
            rec.write(key("screens", "s1", "centroid"), block["t0"], json.dumps(block).encode(), sequence=seq)
    err = one_line_error(cli("replay", str(bad)), "nothing usable", "rejected", code=1)
    assert "bad_fs 5" in err


def test_replay_refuses_the_same_file_twice(small, tmp_path):
    link = tmp_path / "link.mcap"
    link.symlink_to(small)
    for second in (str(small), str(tmp_path / "." / small.name), str(link)):
        one_line_error(cli("replay", str(small), second), "twice")


def test_ctrl_c_in_replay_is_one_line_and_130_and_leaves_no_output(tmp_path):
    rec, out = tmp_path / "long.mcap", tmp_path / "features.mcap"
    assert cli("monitor", "simulate", "--out", str(rec), "--duration", "600").returncode == 0
    for delay in (0.4, 1.5):  # while importing, and while replaying
        proc = subprocess.Popen([sys.executable, "-m", "replay", str(rec), "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130 and err == "interrupted\n", err
        assert not out.exists()


def test_replay_refuses_a_state_dir_it_would_not_read(tmp_path):
    """Without baseline = "learn" the baselines are never read; a misspelt folder would silently commission
    from the recording instead of using the screen's baseline."""
    kb65 = str(Path(__file__).parent.parent / "recordings" / "paper-kb65.mcap")
    state = tmp_path / "state"
    state.mkdir()
    one_line_error(cli("replay", kb65, "--state-dir", str(state), "--quiet"), "--state-dir", 'baseline = "learn"')
    cfg = tmp_path / "learn.toml"
    cfg.write_text('[pipeline]\nbaseline = "learn"\n')
    one_line_error(cli("replay", kb65, "--state-dir", str(tmp_path / "stat"), "--config", str(cfg), "--quiet"),
                   "--state-dir", "not a folder")
    assert cli("replay", kb65, "--state-dir", str(state), "--config", str(cfg), "--quiet").returncode == 0


def test_evaluate_refuses_what_could_judge_no_case(tmp_path):
    """Runs shorter than a window, or sensors that cannot see six motions, end every case unknown: scoring them
    would print health errors and false-alarm counts of verdicts never made."""
    one_line_error(cli("monitor", "evaluate", "--quick", "--duration", "2"), "--duration", "one window")
    line = tmp_path / "line.toml"
    line.write_text("".join(f'[[sensor]]\nname = "s{i}"\nposition = [{i}, 0, 0]\n' for i in range(4)))
    one_line_error(cli("monitor", "evaluate", "--quick", "--accel", str(line)), "--accel", "six motions")
