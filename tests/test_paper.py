"""`python -m monitor paper` reproduces the paper's tables within the stated tolerances."""

import json
import subprocess
import sys

import pytest

from monitor.physics.paper import PAPER


@pytest.fixture(scope="module")
def report():
    out = subprocess.run([sys.executable, "-m", "monitor", "paper", "--json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def test_json_has_the_contract_keys(report):
    assert set(report["table2"]) >= {"x_pp_m", "y_pp_m", "theta_z_pp_deg", "main_frequency_hz", "delta_m"}
    assert len(report["table5"]) == 18
    assert {r["side"] for r in report["table5"]} == {"feed", "discharge"}
    assert [r["health"] for r in report["table5"][:9]] == PAPER["table5_health"]
    for r in report["table5"]:
        assert set(r) >= {"side", "health", "x_pp_m", "y_pp_m", "z_pp_m"}
    assert set(report["slope_signs"]) == {"A", "B", "C", "D"}
    assert set(report["delta_theta_z_sign"]) == {"feed", "discharge"}
    assert [(v["group"], v["health"]) for v in report["validation"]] == [("B", 0.65), ("C", 0.85)]


def test_table2(report):
    t, p = report["table2"], PAPER["table2"]
    assert t["x_pp_m"] == pytest.approx(p["x_pp_m"], rel=2e-3)
    assert t["y_pp_m"] == pytest.approx(p["y_pp_m"], rel=2e-3)
    assert t["theta_z_pp_deg"] == pytest.approx(p["theta_z_pp_deg"], rel=5e-3)
    assert round(t["main_frequency_hz"], 1) == 16.2


def test_table5_x_and_y_on_every_row(report):
    for row in report["table5"]:
        px, py, _ = PAPER["table5"][row["side"]]
        i = PAPER["table5_health"].index(row["health"])
        assert row["x_pp_m"] == pytest.approx(px[i] * 1e-3, rel=1e-3)
        assert row["y_pp_m"] == pytest.approx(py[i] * 1e-3, rel=1e-3)


def test_signs_equal_the_papers(report):
    for g, (sx, sy) in PAPER["slope_signs"].items():
        assert report["slope_signs"][g] == {"theta_x_theta_z": sx, "theta_y_theta_z": sy}
    assert report["delta_theta_z_sign"] == PAPER["delta_theta_z_sign"]
    assert report["slope_signs_same_for_all_health"] is True


def test_eq13_on_model_responses_is_near_the_papers_validation(report):
    for v in report["validation"]:
        assert abs(v["estimated"] - v["paper_estimated"]) < 0.05


def test_text_report_says_why_z_cannot_match():
    out = subprocess.run([sys.executable, "-m", "monitor", "paper"], check=True,
                         capture_output=True, text=True).stdout
    assert "z_pp cannot match" in out and "DIFFERENT" not in out
