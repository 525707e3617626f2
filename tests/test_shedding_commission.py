"""Load shedding spares a screen being commissioned on request (issue 9): shed by the turns, or in a fixed
subset, its commissioning would stall or never finish on a daemon that stays overloaded."""

from __future__ import annotations

import json
import time

import pytest
import zenoh

from monitor.live.overload import Overload
from monitor.live.shedding import ShedSettings, rank
from monitor.pipeline.config import MonitorConfig, PipelineSettings

from .zenoh_helpers import Collector, follow, live_monitor, load_publisher, overloading_screens, quiesce, wait_until

# solo (run alone, after the others: README, Tests): an overloaded daemon, as in test_shedding.py
pytestmark = pytest.mark.solo


def test_a_screen_commissioning_on_request_is_kept_at_every_turn_until_its_commissioning_ends():
    """keep 0.05, turns of 5 s (a round of 100 s): the commissioning screen is analysed at every tick of a round
    (unprotected, it would be shed at nineteen in twenty), raises no not_monitored and is named in the reply;
    once the pipeline says its commissioning ended it takes its turns again."""
    commissioning = {"s7"}
    ov = Overload(ShedSettings(turn_s=5.0, calm_s=1e9), 600.0, 5.0, commissions=lambda sid: sid in commissioning)
    ids = [f"s{i}" for i in range(100)]
    ov.shedder.keep = 0.05
    ov.commissioning("s7")
    now, alerts, shed_at = time.monotonic(), [], []
    for i in range(100):
        alerts += ov.tick(now + i, 0.0, 0, ids, {})
        shed_at.append(ov.is_shed("s7"))
    assert not any(shed_at) and ov.reply()["commissioning"] == ["s7"]
    assert not [a for a in alerts if a.screen_id == "s7"]
    commissioning.clear()  # learned, refused or forgotten
    for i in range(100, 200):
        ov.tick(now + i, 0.0, 0, ids, {})
        shed_at.append(ov.is_shed("s7"))
    assert ov.reply()["commissioning"] == [] and 80 <= sum(shed_at[100:]) <= 99


def _commission(s: zenoh.Session, sid: str) -> dict:
    replies = [r.ok for r in s.get(f"screens/{sid}/commission", timeout=10.0) if r.ok is not None]
    assert len(replies) == 1
    return json.loads(replies[0].payload.to_bytes())


def test_an_overloaded_daemon_keeps_a_screen_commissioning_until_it_is_commissioned_then_sheds_it(tmp_path):
    """Over real Zenoh: screens at 20x real time, three times what the worker can analyse, a fixed subset
    (``--shed-turn-s 0``), and a commissioning of 200 s of steady running (10 s of the run) asked for the
    healthy screen ranked to be shed first. While
    the daemon is overloaded it is never shed as it commissions (its status says so under
    ``monitor.shedding.commissioning``), and its commissioning finishes; then it is released, and shed as
    its rank says (before: shed at the cut, it never finished)."""
    seconds, speed = 300.0, 20.0
    n = overloading_screens(tmp_path / "capacity", speed)
    sid = max((f"load{i:05d}" for i in range(1, n)), key=rank)  # load00000 is the faulty one
    cfg = MonitorConfig(pipeline=PipelineSettings(commissioning_s=200.0))
    settings = ShedSettings(sustain=2, calm_s=600.0, turn_s=0.0)  # no screen taken back while the load lasts
    with live_monitor(tmp_path / "rec", config=cfg, shed=settings) as (mon, s):
        assert _commission(s, sid)["commissioning"] == "starts with its first block"
        c = Collector(s)
        pub = load_publisher(mon.endpoint, n, seconds, speed)
        overloaded = [st for sts in follow(pub, lambda: mon.status([sid])) for st in sts
                      if st["monitor"]["shedding"]["keep"] < 1.0]
        assert pub.returncode == 0 and quiesce(mon, c)
        learning = [st for st in overloaded if st["learning_baseline"]]
        assert learning and rank(sid) >= learning[0]["monitor"]["shedding"]["keep"]  # its rank says: shed
        assert all(st["monitor"]["shedding"]["commissioning"] == [sid] and not st["shed"] for st in learning)
        done = mon.status([sid])[0]
        assert done["baseline"]["source"] == "learned" and not done["learning_baseline"], done["baseline"]
        assert wait_until(lambda: mon.overload.is_shed(sid), 5)  # released: the fixed subset sheds it now
        assert mon.status([sid])[0]["monitor"]["shedding"]["commissioning"] == []
        assert c.wait(lambda c: any(a["screen_id"] == sid and a["kind"] == "not_monitored" for a in c.alerts), 5)
    print(f"\n{sid} (rank {rank(sid):.2f}) commissioned from {done['baseline']['learned_from_s']:.0f} s of steady running "
          f"while the daemon kept {learning[-1]['monitor']['shedding']['keep']:.0%} of its screens; shed once done")
