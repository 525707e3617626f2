"""Access control with Zenoh's own mechanisms, over real sessions on loopback: mutual TLS with
certificates made here (trustme), user/password, the monitor's ACL; and one-line errors for every
Zenoh session problem through the real CLI."""

import json
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import trustme

from monitor.live.transport import Security, SessionError, free_port, loopback, open_session, zenoh_config

from .zenoh_helpers import Collector, daemon, wait_until

PW = {"monitor": "m0nitor-pw", "sensor": "s3nsor-pw"}


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """A CA, certificates it signed for the monitor, a sensor and a dashboard, one signed by
    another CA, the users file and password files."""
    d = tmp_path_factory.mktemp("pki")
    ca, rogue = trustme.CA(), trustme.CA()
    ca.cert_pem.write_to_path(d / "ca.pem")
    for name, issuer in (("monitor", ca), ("sensor", ca), ("viewer", ca), ("rogue", rogue)):
        cert = issuer.issue_cert("127.0.0.1", "localhost", common_name=name)
        cert.private_key_pem.write_to_path(d / f"{name}.key")
        cert.cert_chain_pems[0].write_to_path(d / f"{name}.pem")
    (d / "users.txt").write_text("".join(f"{u}:{p}\n" for u, p in PW.items()))
    for user, pw in {**PW, "wrong": "not-the-password"}.items():
        (d / f"{user}.pw").write_text(pw + "\n")
    return d


def creds(d: Path, cert: str, user: str | None = None, pw: str | None = None, **kw) -> Security:
    return Security(tls_cert=d / f"{cert}.pem", tls_key=d / f"{cert}.key", tls_ca=d / "ca.pem", user=user,
                    password_file=d / f"{pw or user}.pw" if user else None, **kw)


def cli_creds(d: Path, cert: str, user: str) -> list[str]:
    return ["--tls-cert", str(d / f"{cert}.pem"), "--tls-key", str(d / f"{cert}.key"), "--tls-ca", str(d / "ca.pem"),
            "--user", user, "--password-file", str(d / f"{user}.pw")]


def client_conf(ep: str, sec: Security):
    return zenoh_config(connect=[ep], mode="client", security=sec)


@contextmanager
def router(d: Path, acl: bool = True):
    """An in-process stand-in for the monitor's session: TLS, users file, ACL, router mode."""
    ep = loopback(free_port(), "tls")
    sec = creds(d, "monitor", users_file=d / "users.txt", acl_prefix="screens" if acl else None)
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
                       for r in viewer.get("screens/s1/status", timeout=2) if r.ok is not None]
            mine = [r.ok.payload.to_string() for r in sensor.get("screens/s1/status", timeout=2) if r.ok is not None]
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


def test_the_monitor_works_end_to_end_over_tls_with_auth_and_acl(pki, tmp_path):
    secure = [*cli_creds(pki, "monitor", "monitor")[:6], "--users-file", str(pki / "users.txt"), "--acl"]
    with daemon(tmp_path / "rec", *secure, protocol="tls") as (port, proc, lines), \
            open_session(zenoh_config(connect=[ep := loopback(port, "tls")],
                                      security=creds(pki, "viewer", "monitor"))) as viewer:
        got = Collector(viewer)
        assert wait_until(lambda: connected(viewer))
        time.sleep(0.5)
        sim = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--screen", "b60", "--fault", "B:0.6",
                              "--duration", "40", "--speed", "0", "--seed", "3", "--connect", ep,
                              *cli_creds(pki, "sensor", "sensor")], capture_output=True, text=True, timeout=120)
        assert sim.returncode == 0, sim.stderr
        assert got.wait(lambda c: any(a["kind"] == "spring_fault" and a["active"] for a in c.alerts), 60), lines
        status = [json.loads(r.ok.payload.to_bytes()) for r in viewer.get("screens/b60/status", timeout=5) if r.ok]
        proc.terminate()
        assert proc.wait(30) == 0
    spring = [a for a in got.alerts if a["kind"] == "spring_fault"]
    assert {a["screen_id"] for a in spring} == {"b60"} and {a["location"] for a in spring} == {"B"}
    assert got.features and status and status[0]["screen_id"] == "b60"


# --- one-line errors through the real CLI -----------------------------------------------------

def cli(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_one_line(proc: subprocess.CompletedProcess, *words: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture(scope="module")
def bad_files(pki):
    d = pki / "bad"
    d.mkdir(exist_ok=True)
    (d / "syntax.json5").write_text('{mode: "peer", listen: }')
    (d / "unknown.json5").write_text("{bogus_key: 1}")
    (d / "array.json5").write_text("[1, 2]")
    (d / "latin1.json5").write_bytes('{metadata: {name: "Bergbau Grüße"}}'.encode("latin-1"))
    (d / "notpem.pem").write_text("not a certificate\n")
    (d / "empty.pw").write_text("\n")
    (d / "users-bad.txt").write_text("monitor\n")
    return d


ERRORS = [  # (argv after the command, words the line must name)
    (["--listen", "tcp:127.0.0.1:7447"], ["--listen", "tcp:127.0.0.1:7447", "<protocol>/<address>"]),
    (["--listen", "tcp/127.0.0.1:99999"], ["--listen", "port"]),
    (["--connect", "tcp/localhost"], ["--connect", "port"]),
    (["--zenoh-config", "{d}/missing.json5"], ["--zenoh-config", "missing.json5", "No such file"]),
    (["--zenoh-config", "{d}"], ["--zenoh-config", "directory"]),
    (["--zenoh-config", "{d}/syntax.json5"], ["--zenoh-config", "syntax.json5", "not JSON5", "line 1"]),
    (["--zenoh-config", "{d}/unknown.json5"], ["--zenoh-config", "unknown field `bogus_key`"]),
    (["--zenoh-config", "{d}/array.json5"], ["--zenoh-config", "JSON5 object"]),
    (["--zenoh-config", "{d}/latin1.json5"], ["--zenoh-config", "latin1.json5", "not UTF-8"]),
    (["--mode", "client", "--connect", "tcp/127.0.0.1:{free}"], ["--connect", "no Zenoh router answered"]),
    (["--tls-cert", "{d}/missing.pem", "--tls-key", "{p}/sensor.key", "--tls-ca", "{p}/ca.pem"],
     ["--tls-cert", "missing.pem", "No such file"]),
    (["--tls-cert", "{p}/sensor.pem", "--tls-key", "{d}", "--tls-ca", "{p}/ca.pem"], ["--tls-key", "directory"]),
    (["--tls-cert", "{p}/sensor.pem", "--tls-key", "{p}/sensor.key", "--tls-ca", "{d}/notpem.pem"],
     ["--tls-ca", "notpem.pem", "not a PEM file"]),
    (["--tls-cert", "{p}/sensor.pem"], ["--tls-cert", "--tls-key", "--tls-ca"]),
    (["--connect", "tcp/127.0.0.1:7447", "--tls-cert", "{p}/sensor.pem", "--tls-key", "{p}/sensor.key",
      "--tls-ca", "{p}/ca.pem"], ["--connect", "tls/"]),
    (["--user", "sensor"], ["--user", "--password-file"]),
    (["--user", "sensor", "--password-file", "{d}/empty.pw"], ["--password-file", "empty"]),
    (["--user", "sensor", "--password-file", "{d}/missing.pw"], ["--password-file", "No such file"]),
]


@pytest.mark.parametrize("argv, words", ERRORS, ids=[" ".join(a)[:40] for a, _ in ERRORS])
def test_every_session_problem_is_one_line_naming_the_option(pki, bad_files, argv, words):
    fill = {"d": str(bad_files), "p": str(pki), "free": str(free_port())}
    argv = [a.format(**fill) for a in argv]
    assert_one_line(cli("monitor", "commission", "s1", *argv), *(w.format(**fill) for w in words))


def test_monitor_run_errors_name_the_option(pki, bad_files, tmp_path):
    rec = str(tmp_path / "rec")
    cases = [(["--acl"], ["--acl", "--users-file"]),
             (["--users-file", f"{bad_files}/users-bad.txt"], ["--users-file", ":1", "user:password"]),
             (["--listen", "tls/127.0.0.1:0", "--tls-cert", f"{pki}/monitor.pem", "--tls-key", f"{pki}/sensor.key",
               "--tls-ca", f"{pki}/ca.pem"], ["TLS", "--tls-key"])]
    for argv, words in cases:
        assert_one_line(cli("monitor", "run", "--record-dir", rec, "--duration", "1", *argv), *words)
    assert not (tmp_path / "rec").exists() or not list((tmp_path / "rec").iterdir())


def test_a_second_monitor_on_the_same_endpoint_is_one_line(tmp_path):
    with daemon(tmp_path / "first") as (port, proc, _):
        second = cli("monitor", "run", "--listen", loopback(port), "--record-dir", str(tmp_path / "second"),
                     "--duration", "5")
        assert proc.poll() is None  # the first one goes on
    assert_one_line(second, f"--listen tcp/127.0.0.1:{port}", "already in use")
    assert not (tmp_path / "second").exists()


def test_replay_publish_opens_its_session_through_the_same_checks(pki, bad_files, tmp_path):
    rec = tmp_path / "x.mcap"
    sim = cli("monitor", "simulate", "--out", str(rec), "--duration", "1")
    assert sim.returncode == 0, sim.stderr
    assert_one_line(cli("replay", str(rec), "--publish", "--zenoh-config", f"{bad_files}/latin1.json5"), "not UTF-8")
    assert_one_line(cli("replay", str(rec), "--publish", "--mode", "client", "--connect",
                        loopback(free_port())), "no Zenoh router answered")


# --- a config file keeps the loopback-only defaults unless it sets them -------------------------

def test_a_config_file_keeps_loopback_only_defaults_unless_it_sets_them(tmp_path):
    plain = tmp_path / "plain.json5"
    plain.write_text('// a router elsewhere\n{mode: "peer", connect: {endpoints: ["tcp/127.0.0.1:7447"]}}')
    conf = zenoh_config(config_file=plain)
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == []
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]
    own = tmp_path / "own.json5"
    own.write_text('{scouting: {multicast: {enabled: true}}, listen: {endpoints: ["tcp/127.0.0.1:0"]}}')
    conf = zenoh_config(config_file=own)
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is True
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]
    conf = zenoh_config(listen=["tcp/127.0.0.1:9"], config_file=own)  # the command line wins
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:9"]
