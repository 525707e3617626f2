"""Field test of the scale-out (README, Scale-out), as a user runs it: ``monitor router``, daemons
behind it, ``monitor simulate`` and a client into them, all real processes on loopback.

Both cases are failures found that way (a failover pair on ``*`` and ``**`` was two groups, both active;
a peer-mode daemon behind a router seemed never to connect: it did, but Zenoh does not route between two
peers through a router, so the peer sensor's blocks never reached it).
"""

from __future__ import annotations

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


def _role(p: Proc) -> str:
    """The last role a failover daemon logged: ACTIVE, standby, or "" (none yet)."""
    roles = ["ACTIVE" if "ACTIVE" in x else "standby" for x in p.lines if "ACTIVE" in x or "standby (" in x]
    return roles[-1] if roles else ""


def test_a_failover_pair_on_every_screen_spelled_star_and_double_star_elects_one_active(tmp_path):
    """One group, so one active once the tokens have met (before, two groups: both active for good), and it is
    the older: a newcomer whose first snapshots miss its token on a loaded machine (CI did) yields to it."""
    with router() as endpoint:
        a = monitor_daemon(endpoint, tmp_path / "a", "--failover", "--no-record")  # --screens '*', the default
        a.wait_for("ACTIVE")
        b = monitor_daemon(endpoint, tmp_path / "b", "--failover", "--screens", "**", "--no-record")
        assert wait_until(lambda: sorted(map(_role, (a, b))) == ["ACTIVE", "standby"], 20), "".join(a.lines + b.lines)
        time.sleep(2.0)  # and it holds
        roles = [_role(a), _role(b)]
        assert a.stop() == 0 and b.stop() == 0
    assert roles == ["ACTIVE", "standby"], "".join(a.lines + b.lines)


def test_a_peer_daemon_started_before_its_router_serves_the_routers_clients_once_it_is_up(tmp_path):
    """A peer-mode daemon that listens nowhere, started before its router, connects once the router is up
    and serves the router's clients (Zenoh does not route between two peers through a router: README,
    Scale-out; a peer-mode sensor there would reach it only over a link of its own)."""
    endpoint = loopback(free_port())
    d = Proc("run", "--mode", "peer", "--connect", endpoint, "--no-record", "--summary-every", "3600")
    d.wait_for("monitoring")
    r = Proc("router", "--listen", endpoint)
    r.wait_for("listening on")
    sc = Scenario(screen_id="early-1", duration_s=3, seed=1, t0=round(time.time(), 3))
    with zenoh.open(zenoh_config(connect=[endpoint], mode="client")) as s:
        served = False
        end = time.monotonic() + 30  # Zenoh's connect retry backs off to 4 s at most (its defaults)
        while not served and time.monotonic() < end:
            stream(s, ScreenModel(), [sc], speed=0)
            served = any(x["screen_id"] == "early-1" for x in statuses(s, "screens/early-1/status"))
    assert d.stop() == 0 and r.stop() == 0
    assert served, "".join(d.lines)


def test_simulate_behind_a_router_counts_no_block_unheard_when_a_daemon_took_them_all(tmp_path):
    """A new key's publisher learns of the daemon's subscription through the router a moment late; its
    first blocks were still delivered, so simulate must not call them unheard (it did: 1 to 6 of 1,830)."""
    with router() as endpoint:
        d = monitor_daemon(endpoint, tmp_path / "rec")
        screens = [arg for i in range(20) for arg in ("--screen", f"r{i}")]
        sim = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--mode", "client", "--connect", endpoint,
                              "--duration", "3", "--speed", "0", *screens], capture_output=True, text=True, timeout=120)
        with zenoh.open(zenoh_config(connect=[endpoint], mode="client")) as s:
            assert wait_until(lambda: sum(x["blocks"] for x in statuses(s)) == 600, 20)
        assert d.stop() == 0
    assert sim.returncode == 0, sim.stderr
    assert "published 600 blocks" in sim.stderr and "no subscriber" not in sim.stderr, sim.stderr


def test_monitor_status_names_a_screen_two_daemons_with_overlapping_shares_serve(tmp_path):
    """Overlapping --screens ('north-$*' and '*') analyse north-1 twice; Zenoh's default consolidation
    would keep one reply per key and hide it: monitor status shows one row and names the screen."""
    with router() as endpoint:
        a = monitor_daemon(endpoint, tmp_path / "a", "--screens", "north-$*", "--no-record")
        b = monitor_daemon(endpoint, tmp_path / "b", "--no-record")
        sim = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--mode", "client", "--connect", endpoint,
                              "--duration", "2", "--speed", "0", "--screen", "north-1", "--screen", "south-1"],
                             capture_output=True, text=True, timeout=120)
        with zenoh.open(zenoh_config(connect=[endpoint], mode="client")) as s:
            assert wait_until(lambda: sorted(x["blocks"] for x in statuses(s)) == [20, 20, 20], 20), statuses(s)
        st = subprocess.run([sys.executable, "-m", "monitor", "status", "--mode", "client", "--connect", endpoint],
                            capture_output=True, text=True, timeout=60)
        assert a.stop() == 0 and b.stop() == 0
    assert sim.returncode == 0 and st.returncode == 0, st.stderr
    lines = st.stdout.splitlines()
    assert sum(line.startswith("north-1 ") for line in lines) == 1, st.stdout
    assert lines[-1].startswith("WARNING: 1 screen served by more than one monitor") and "north-1" in lines[-1], st.stdout
    assert "2 screens" in lines[-2], st.stdout


def test_workers_in_client_mode_with_no_router_is_one_line_as_a_lone_daemon():
    """--workers N makes the parent a router (which retries); with --mode client it must still find its
    router at start, as one process does, or say so in one line (exit 2)."""
    dead = loopback(free_port())
    runs = [subprocess.run([sys.executable, "-m", "monitor", "run", "--mode", "client", "--connect", dead, "--no-record",
                            "--duration", "5", *extra], capture_output=True, text=True, timeout=60)
            for extra in ([], ["--workers", "2"])]
    for r in runs:
        assert r.returncode == 2, r.stderr
        (line,) = [x for x in r.stderr.splitlines() if x.strip()]
        assert line.startswith(f"error: --connect {dead}: no Zenoh router answered"), r.stderr
