"""The public API: exports, the exception family, one-line CLI errors, schemas that follow the dataclasses."""

import dataclasses
import json
import subprocess
import sys

import pytest

import monitor
from monitor import errors
from monitor.constants import Level, State
from monitor.io.schemas import ALERT, FEATURES
from monitor.records import Alert, Features


def test_the_package_exports_its_entry_points():
    for name in monitor.__all__:
        assert getattr(monitor, name) is not None, name
    assert monitor.Pipeline.__module__ == "monitor.pipeline.core"


def test_importing_monitor_loads_neither_zenoh_nor_matplotlib():
    code = "import sys, monitor; from monitor import Pipeline, replay; print('zenoh' in sys.modules, " \
           "'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_one_exception_family():
    for cls in (errors.InvalidBlock, errors.ModelError, errors.ParamsError, errors.ScenarioError,
                errors.ConfigError, errors.RecordingError):
        assert issubclass(cls, errors.MonitorError) and issubclass(cls, ValueError)


def test_enums_serialise_as_their_values():
    assert json.dumps([State.FAULTY, Level.ALARM]) == '["faulty", "alarm"]'
    assert f"{Level.ALARM:8}|" == "alarm   |"


@pytest.mark.parametrize("cls,schema", [(Features, FEATURES), (Alert, ALERT)])
def test_schemas_list_every_dataclass_field(cls, schema):
    assert list(schema["properties"]) == [f.name for f in dataclasses.fields(cls)]


@pytest.mark.parametrize("argv", [["monitor", "simulate", "--out", "{tmp}/x.mcap", "--mass", "12", "--duration", "1"],
                                  ["monitor", "paper", "--screen-params", "{tmp}/missing.toml"],
                                  ["replay", "{tmp}/missing.mcap"]])
def test_cli_errors_are_one_line(tmp_path, argv):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    proc = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and proc.stderr.startswith("error: ")
