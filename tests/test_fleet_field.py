"""Field test of the scale-out (README, Scale-out), as a user runs it: ``monitor router``, daemons
behind it, ``monitor simulate`` and a client into them, all real processes on loopback.

Both cases are failures found that way, marked ``xfail(strict=True)`` until they are fixed.
"""

from __future__ import annotations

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


@pytest.mark.xfail(strict=True, reason="the failover group is a hash of the canonical --screens expression: '*' and '**', both "
                   "'every screen' in the README, are two groups, so both daemons of the pair are active and both alert")
def test_a_failover_pair_on_every_screen_spelled_star_and_double_star_elects_one_active(tmp_path):
    with router() as endpoint:
        a = monitor_daemon(endpoint, tmp_path / "a", "--failover", "--no-record")  # --screens '*', the default
        a.wait_for("ACTIVE")
        b = monitor_daemon(endpoint, tmp_path / "b", "--failover", "--screens", "**", "--no-record")
        assert wait_until(lambda: any("ACTIVE" in x or "standby (" in x for x in b.lines), 15), "".join(b.lines)
        time.sleep(1.0)  # the tokens have met
        assert a.stop() == 0 and b.stop() == 0
    assert sum(any("ACTIVE" in x for x in p.lines) for p in (a, b)) == 1, "".join(a.lines + b.lines)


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
