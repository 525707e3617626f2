"""The failover election at start-up (issue 9): a newcomer whose first view of its group misses the active
daemon must not take over from it. Real Zenoh routers and clients on loopback, no mocks."""

from __future__ import annotations

import signal
import time

import pytest
import zenoh

from monitor.live.failover import QUERY_TIMEOUT_S, Failover
from monitor.live.transport import free_port, loopback, zenoh_config

from .scaleout_helpers import Proc, kill_leftovers
from .zenoh_helpers import wait_until

# solo (run alone, after the others: README, Tests): liveliness leases and snapshot timeouts, by the wall clock
pytestmark = pytest.mark.solo


@pytest.fixture(autouse=True)
def _no_leftovers():
    yield
    kill_leftovers()


def _client(endpoint: str) -> zenoh.Session:
    return zenoh.open(zenoh_config(connect=[endpoint], mode="client"))


def _join(group: list[Failover], session: zenoh.Session) -> Failover:
    """A daemon's election on ``session``, kept in ``group`` to be closed."""
    group.append(Failover(session, "screens", "n-$*"))
    return group[-1]


def _close(group: list[Failover], sessions: list[zenoh.Session]) -> None:
    """Stop the elections before their sessions close (a failed test too: no thread asks a closed session)."""
    for f in group:
        f.close()
    for s in sessions:
        s.close()


def test_a_newcomer_that_claimed_unaware_of_an_older_active_yields_when_their_tokens_meet():
    """Two routers not yet linked: the newcomer behind the second sees an empty group, rightly by its view, and
    claims. Once a third router links them the tokens meet, and the established one stays (before: the later
    key won, so the warm daemon stepped down for the fresh one)."""
    first, second = loopback(free_port()), loopback(free_port())
    with zenoh.open(zenoh_config(listen=[first], mode="router")), \
            zenoh.open(zenoh_config(listen=[second], mode="router")):
        sessions, group = [_client(first), _client(second)], []
        try:
            old = _join(group, sessions[0])
            assert wait_until(lambda: old.active, 10)
            new = _join(group, sessions[1])
            assert wait_until(lambda: new.active, 10)  # alone behind its router: a fresh claim
            with zenoh.open(zenoh_config(connect=[first, second], mode="router")):  # the routers meet
                assert wait_until(lambda: not new.active, 10)
                time.sleep(1.0)  # and it holds
                assert old.active and not new.active
        finally:
            _close(group, sessions)


def test_a_newcomer_whose_snapshots_time_out_does_not_claim(tmp_path):
    """A router too slow to answer (stopped here: the CI's loaded machine, in the extreme) times the newcomer's
    liveliness queries out; a timed-out snapshot is no evidence that the group is empty (before: it counted as
    one, two in a row made the newcomer active, and the established daemon stepped down once they met)."""
    endpoint = loopback(free_port())
    r = Proc("router", "--listen", endpoint)
    r.wait_for("listening on")
    sessions, group = [_client(endpoint), _client(endpoint)], []
    try:
        old = _join(group, sessions[0])
        assert wait_until(lambda: old.active, 10)
        r.proc.send_signal(signal.SIGSTOP)
        try:
            new = _join(group, sessions[1])
            time.sleep(2 * QUERY_TIMEOUT_S + 1.0)  # two snapshots timed out (Zenoh's lease, 10 s, holds the links)
            assert not new.active
        finally:
            r.proc.send_signal(signal.SIGCONT)
        assert wait_until(lambda: new.resolved, 10)
        time.sleep(1.0)  # any token declared meanwhile has met the other
        assert old.active and not new.active
    finally:
        _close(group, sessions)
        assert r.stop() == 0
