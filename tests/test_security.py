"""Access control with Zenoh's own mechanisms, over real sessions on loopback: mutual TLS with
certificates made here (trustme), user/password, the monitor's ACL, end to end through the CLI
with what ``monitor security-config`` writes."""

import json
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import zenoh

from monitor.live.transport import Security, SessionError, free_port, loopback, open_session, zenoh_config

from .security_helpers import assert_one_line, cli, creds, pki_fixture  # noqa: F401 - the pki fixture
from .zenoh_helpers import Collector, daemon, wait_until

ALL = zenoh.ConsolidationMode.NONE  # every reply, not the latest per key

def client_conf(ep: str, sec: Security):
    return zenoh_config(connect=[ep], mode="client", security=sec)


@contextmanager
def router(d: Path, acl: bool = True, users: str = "users.txt"):
    """An in-process stand-in for the monitor's session: TLS, users file, ACL, router mode."""
    ep = loopback(free_port(), "tls")
    sec = creds(d, "monitor", users_file=d / users, acl_prefix="screens" if acl else None)
    with open_session(zenoh_config(listen=[ep], mode="router", security=sec)) as s:
        yield ep, s


def connected(session) -> bool:
    return bool(list(session.info.routers_zid()) or list(session.info.peers_zid()))


def test_a_client_without_the_ca_or_with_a_foreign_certificate_never_connects(pki):
    with router(pki) as (ep, mon):
        got = []
        pub = mon.declare_publisher("screens/s1/alerts")
        for mode in ("client", "peer"):
            for label, sec in (("no TLS at all", Security(user="monitor", password_file=pki / "monitor.pw")),
                               ("foreign CA", creds(pki, "rogue", "monitor"))):
                if mode == "client":  # refused at once, one line naming the endpoint
                    with pytest.raises(SessionError, match="no Zenoh router answered"):
                        open_session(client_conf(ep, sec))
                    continue
                with open_session(zenoh_config(connect=[ep], security=sec)) as s:  # a peer keeps trying
                    s.declare_subscriber("screens/**", lambda smp: got.append(label))
                    for _ in range(10):
                        pub.put(b"{}")
                        time.sleep(0.2)
                    assert not connected(s), label
        assert got == []
        with open_session(zenoh_config(connect=[ep], security=creds(pki, "viewer", "monitor"))) as s:
            s.declare_subscriber("screens/*/alerts", lambda smp: got.append("legit"))
            assert wait_until(lambda: connected(s))
            assert wait_until(lambda: pub.put(b"{}") or "legit" in got)  # the same router, legitimately


def test_a_wrong_password_or_an_unknown_user_is_refused(pki):
    with router(pki) as (ep, _):
        for sec in (creds(pki, "sensor", "sensor", pw="wrong"), creds(pki, "sensor"),
                    Security(tls_cert=pki / "sensor.pem", tls_key=pki / "sensor.key", tls_ca=pki / "ca.pem",
                             user="intruder", password_file=pki / "sensor.pw")):
            with pytest.raises(SessionError, match="no Zenoh router answered"):
                open_session(client_conf(ep, sec))
        with open_session(client_conf(ep, creds(pki, "sensor", "sensor"))) as s:
            assert connected(s)


def spoof(pki: Path, acl: bool) -> tuple[list[str], list[str], list[str], list[str]]:
    """A sensor publishes centroid and a fake alert, and declares a fake status queryable; returns
    what the monitor received, what a monitor-rights dashboard received, its and the sensor's replies
    to status queries (both in client mode, the monitor their router)."""
    with router(pki, acl) as (ep, mon):
        centroid: list[str] = []
        mon.declare_subscriber("screens/*/centroid", lambda s: centroid.append(s.payload.to_string()))
        mon.declare_queryable("screens/s1/status", lambda q: q.reply("screens/s1/status", b"monitor"))
        with open_session(client_conf(ep, creds(pki, "viewer", "monitor"))) as viewer, \
                open_session(client_conf(ep, creds(pki, "sensor", "sensor"))) as sensor:
            alerts: list[str] = []
            viewer.declare_subscriber("screens/*/alerts", lambda s: alerts.append(s.payload.to_string()))
            sensor.declare_queryable("screens/s1/status", lambda q: q.reply("screens/s1/status", b"sensor"))
            assert wait_until(lambda: connected(viewer) and connected(sensor))
            time.sleep(1.0)  # declarations propagate
            for i in range(20):
                sensor.put("screens/s1/centroid", f"block {i}")
                sensor.put("screens/s1/alerts", '{"kind": "spring_fault", "level": "critical"}')
            assert wait_until(lambda: len(centroid) == 20, 5)
            time.sleep(0.5)
            replies = [r.ok.payload.to_string() for _ in range(4)
                       for r in viewer.get("screens/s1/status", timeout=2, consolidation=ALL) if r.ok is not None]
            mine = [r.ok.payload.to_string() for r in sensor.get("screens/s1/status", timeout=2, consolidation=ALL)
                    if r.ok is not None]
            return centroid, alerts, replies, mine


def test_an_authenticated_sensor_publishes_centroid_but_cannot_alert_nor_answer_status(pki):
    centroid, alerts, replies, sensor_replies = spoof(pki, acl=True)
    assert centroid == [f"block {i}" for i in range(20)]
    assert alerts == []
    assert replies and set(replies) == {"monitor"}
    assert "monitor" not in sensor_replies  # nor may it query the monitor's status


def test_without_the_acl_the_same_sensor_could_spoof(pki):
    """The control: authentication alone lets the sensor alert and answer (what the ACL stops)."""
    _, alerts, replies, sensor_replies = spoof(pki, acl=False)
    assert len(alerts) == 20
    assert "sensor" in replies
    assert "monitor" in sensor_replies


def test_a_sensor_user_named_for_its_screen_publishes_only_that_screen(pki):
    (pki / "per-screen.txt").write_text((pki / "users.txt").read_text() + "sensor-s1:only-s1\n")
    (pki / "sensor-s1.pw").write_text("only-s1\n")
    with router(pki, users="per-screen.txt") as (ep, mon):
        got: list[str] = []
        mon.declare_subscriber("screens/*/centroid", lambda s: got.append(str(s.key_expr)))
        with open_session(client_conf(ep, creds(pki, "sensor", "sensor-s1"))) as s1, \
                open_session(client_conf(ep, creds(pki, "sensor", "sensor"))) as anyone:
            time.sleep(0.5)
            for i in range(10):
                s1.put("screens/s1/centroid", b"{}")
                s1.put("screens/s2/centroid", b"{}")
                anyone.put("screens/s3/centroid", b"{}")
            assert wait_until(lambda: len(got) >= 20, 5)
            time.sleep(0.5)
    assert sorted(set(got)) == ["screens/s1/centroid", "screens/s3/centroid"] and len(got) == 20


def generated(tmp_path: Path) -> tuple[Path, list[list[str]]]:
    """``monitor security-config`` output and the commands it prints, as argument lists."""
    out = tmp_path / "security"
    proc = cli("monitor", "security-config", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    commands = [line.split()[2:] for line in proc.stdout.splitlines()]
    assert [c[:2] for c in commands] == [["monitor", "run"], ["monitor", "simulate"], ["monitor", "commission"]]
    assert oct((out / "sensor.key").stat().st_mode & 0o777) == "0o600"
    return out, commands


def without(argv: list[str], option: str) -> list[str]:
    i = argv.index(option)
    return argv[:i] + argv[i + 2:]


def test_the_monitor_works_end_to_end_over_tls_with_auth_and_acl(tmp_path):
    """The printed commands of ``security-config``: the monitor, a sensor from the JSON5 config it
    wrote (as a sensor that is not this program would), a dashboard; the sensor cannot commission."""
    out, (run, sim, commission) = generated(tmp_path)
    with daemon(tmp_path / "rec", *without(run[2:], "--listen"), protocol="tls") as (port, proc, lines), \
            open_session(zenoh_config(connect=[ep := loopback(port, "tls")], security=creds(out, "dashboard",
                                      "monitor"))) as viewer:
        got = Collector(viewer)
        assert wait_until(lambda: connected(viewer))
        sensor = cli("monitor", "simulate", "--screen", "b60", "--fault", "B:0.6", "--duration", "40", "--speed", "0",
                     "--seed", "3", "--zenoh-config", str(out / "sensor.json5"), "--connect", ep, timeout=120)
        assert sensor.returncode == 0, sensor.stderr
        assert got.wait(lambda c: any(a["kind"] == "spring_fault" and a["active"] for a in c.alerts), 60), lines
        status = [json.loads(r.ok.payload.to_bytes()) for r in viewer.get("screens/b60/status", timeout=5) if r.ok]
        denied = cli("monitor", "commission", "b60", "--timeout", "2",
                     *without(sim[2:], "--connect"), "--connect", ep)
        allowed = cli("monitor", "commission", "b60", *without(commission[3:], "--connect"), "--connect", ep)
        proc.terminate()
        assert proc.wait(30) == 0
    spring = [a for a in got.alerts if a["kind"] == "spring_fault"]
    assert {a["screen_id"] for a in spring} == {"b60"} and {a["location"] for a in spring} == {"B"}
    assert got.features and status and status[0]["screen_id"] == "b60"
    assert denied.returncode == 1 and "no monitor answered" in denied.stderr
    assert allowed.returncode == 0, allowed.stderr


def test_security_config_never_overwrites(tmp_path):
    out, _ = generated(tmp_path)
    before = (out / "ca.key").read_bytes()
    assert_one_line(cli("monitor", "security-config", "--out", str(out)), "--out", "already there")
    assert (out / "ca.key").read_bytes() == before
    assert_one_line(cli("monitor", "security-config", "--out", str(tmp_path / "x"), "--port", "0"), "--port", "'0'")
    assert_one_line(cli("monitor", "security-config", "--out", str(tmp_path / "x"), "--screen", "a/b"), "--screen")
    assert not (tmp_path / "x").exists()


def test_security_config_gives_each_screen_its_own_sensor_user(tmp_path):
    proc = cli("monitor", "security-config", "--out", str(tmp_path / "s"), "--screen", "s1", "--screen", "s1",
               "--screen", "feeder-2")
    assert proc.returncode == 0, proc.stderr
    users = [line.split(":")[0] for line in (tmp_path / "s" / "users.txt").read_text().splitlines()]
    assert users == ["monitor", "sensor", "sensor-s1", "sensor-feeder-2"]
    per_screen = proc.stdout.splitlines()[3:]
    assert len(per_screen) == 2 and "--screen s1 " in per_screen[0] and "--user sensor-s1 " in per_screen[0]
    assert (tmp_path / "s" / "sensor-feeder-2.pw").read_text().strip()
