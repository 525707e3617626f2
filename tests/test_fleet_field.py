"""Field test of the scale-out (README, Scale-out), as a user runs it: ``monitor router``, daemons
behind it, ``monitor simulate`` into them, all real processes on loopback.

Both cases are failures found that way, marked ``xfail(strict=True)`` until they are fixed.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest
import zenoh

from monitor.live.publisher import stream
from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario

from .scaleout_helpers import Proc, kill_leftovers, monitor_daemon, router, statuses
from .zenoh_helpers import wait_until

@pytest.fixture(autouse=True)
def _no_leftovers():
    yield
    kill_leftovers()


@pytest.mark.xfail(strict=True, reason="behind a router, simulate reads each new key's matching status at "
                   "once, before the router has told it of the daemon's subscriber: it counts blocks the daemon "
                   "got as put while no subscriber was listening")
def test_simulate_behind_a_router_counts_no_block_as_unheard_when_the_daemon_got_every_one(tmp_path):
    ids = [f"m-{i}" for i in range(1, 21)]
    with router() as endpoint:
        d = monitor_daemon(endpoint, tmp_path / "d", "--no-record")
        args = [a for sid in ids for a in ("--screen", sid)]
        sim = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--connect", endpoint, *args,
                              "--duration", "3"], capture_output=True, text=True, timeout=120)
        with zenoh.open(zenoh_config(connect=[endpoint])) as s:
            assert wait_until(lambda: sum(r["blocks"] for r in statuses(s)) >= 600, 30)
            got = {r["screen_id"]: r["blocks"] for r in statuses(s)}
        assert d.stop() == 0
    assert sim.returncode == 0, sim.stderr
    line = next(x for x in (sim.stdout + sim.stderr).splitlines() if x.startswith("published"))
    assert got == {sid: 30 for sid in ids}  # the daemon received every block of every screen,
    assert re.fullmatch(r"published 600 blocks", line), line  # so none was put while nobody listened


@pytest.mark.xfail(strict=True, reason="a daemon in --mode peer --connect ROUTER started before the router "
                   "never connects once the router is up: it logs 'monitoring' and serves nothing")
def test_a_peer_daemon_started_before_its_router_serves_once_the_router_is_up(tmp_path):
    endpoint = loopback(free_port())
    d = Proc("run", "--mode", "peer", "--connect", endpoint, "--no-record", "--summary-every", "3600")
    d.wait_for("monitoring")
    r = Proc("router", "--listen", endpoint)
    r.wait_for("listening on")
    sc = Scenario(screen_id="early-1", duration_s=3, seed=1, t0=round(time.time(), 3))
    with zenoh.open(zenoh_config(connect=[endpoint])) as s:
        served = False
        end = time.monotonic() + 30  # Zenoh's connect retry backs off to 4 s at most (its defaults)
        while not served and time.monotonic() < end:
            stream(s, ScreenModel(), [sc], speed=0)
            served = any(x["screen_id"] == "early-1" for x in statuses(s, "screens/early-1/status"))
    assert d.stop() == 0 and r.stop() == 0
    assert served, "".join(d.lines)
