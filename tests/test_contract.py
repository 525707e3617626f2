"""The external contract: keys, CentroidBlock validation, Alert fields, config files."""

import json

import numpy as np
import pytest

from monitor.constants import CHANNELS
from monitor.errors import ConfigError
from monitor.errors import InvalidBlock
from monitor.io.contract import encode_block, key, parse_block, screen_of_key
from monitor.pipeline.config import MonitorConfig
from monitor.records import CentroidBlock


def block_json(**over):
    d = {"screen_id": "s1", "seq": 17, "t0": 1765000001.7, "fs": 1000.0, **{c: [0.1, 0.2] for c in CHANNELS}}
    d.update(over)
    return json.dumps(d).encode()


def test_a_valid_block_round_trips():
    b = parse_block(block_json(extra_field="ignored"))
    assert (b.screen_id, b.seq, b.t0, b.fs, b.n) == ("s1", 17, 1765000001.7, 1000.0, 2)
    again = parse_block(encode_block(b))
    np.testing.assert_allclose(again.data, b.data, rtol=1e-7)
    assert again.t0 == b.t0


@pytest.mark.parametrize("over,reason", [
    ({"screen_id": "a/b"}, "bad_screen_id"), ({"screen_id": "x" * 65}, "bad_screen_id"), ({"screen_id": ""}, "bad_screen_id"),
    ({"seq": -1}, "bad_seq"), ({"seq": 1.5}, "bad_seq"), ({"seq": True}, "bad_seq"),
    ({"t0": "now"}, "bad_t0"), ({"fs": 0}, "bad_fs"), ({"fs": 1e9}, "bad_fs"), ({"fs": 10.0}, "bad_fs"),
    ({"x": [0.1]}, "bad_length"), ({"y": []}, "bad_length"), ({"z": [0.0] * 10001}, "bad_length"),
    ({"theta_x": "abc"}, "bad_length"), ({"theta_y": [0.1, None]}, "non_finite"), ({"theta_z": ["a", "b"]}, "bad_value"),
    ({"x": [0.1, "0.5"]}, "bad_value"), ({"y": [0.1, True]}, "bad_value"), ({"z": [False, 0.0]}, "bad_value"),
    ({"theta_x": [[0.1], [0.2]]}, "bad_value"), ({"theta_y": [0.1, {}]}, "bad_value"),
    ({"theta_z": [None, "0.5"]}, "bad_value"),  # a string is no number, beside a null too
])
def test_invalid_blocks_name_their_reason(over, reason):
    with pytest.raises(InvalidBlock) as e:
        parse_block(block_json(**over))
    assert e.value.reason == reason


def test_not_json_and_not_an_object():
    for payload in (b"", b"\xff\xfe", b"[1]", b"{\"x\": NaN}"):
        with pytest.raises(InvalidBlock) as e:
            parse_block(payload)
        assert e.value.reason in ("bad_json", "bad_screen_id")


def test_keys():
    assert key("screens", "s-1_A", "centroid") == "screens/s-1_A/centroid"
    assert screen_of_key("screens", "screens/s1/centroid", "centroid") == "s1"
    assert screen_of_key("screens", "screens/a b/centroid", "centroid") is None
    assert screen_of_key("screens", "other/s1/centroid", "centroid") is None
    assert screen_of_key("plant/a", "plant/a/s1/status", "status") == "s1"
    with pytest.raises(ValueError):
        key("screens", "../etc", "centroid")


def test_config_files(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[alerts]\nwarning = 0.85\non_delay_s = 3\n[pipeline]\nwindow_s = 12\n")
    c = MonitorConfig.load(f)
    assert (c.alerts.warning, c.alerts.on_delay_s, c.pipeline.window_s) == (0.85, 3.0, 12.0)
    for bad in ("[alerts]\nwarnin = 1\n", "[nope]\n", "[pipeline]\nhop_s = 20\n", "[alerts]\nwarning = 'x'\n",
                "[pipeline]\nbaseline = 'guess'\n", "not toml ["):
        f.write_text(bad)
        with pytest.raises(ConfigError):
            MonitorConfig.load(f)


def test_block_times():
    b = CentroidBlock("s1", 0, 100.0, 1000.0, np.zeros((6, 250)))
    assert b.t_end == pytest.approx(100.25)
