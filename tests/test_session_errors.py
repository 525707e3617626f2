"""One-line errors (exit 2, naming the option) for every Zenoh session problem, through the real
CLI; a Zenoh config file keeps the loopback-only defaults it does not set."""

import json

import pytest

from monitor.live.transport import free_port, loopback, zenoh_config

from .security_helpers import assert_one_line, cli, pki_fixture  # noqa: F401 - the pki fixture
from .zenoh_helpers import daemon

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
             (["--mode", "client", "--connect", loopback(free_port())], ["--connect", "no Zenoh router answered"]),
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


def test_commands_fill_in_only_the_endpoints_a_config_file_leaves_out(pki, tmp_path):
    from monitor.apps.cli import build_parser
    from monitor.apps.cli_common import session_from_args

    def endpoints(*argv: str, serve: bool = False) -> tuple[list[str], list[str], str]:
        conf = session_from_args(build_parser().parse_args(list(argv)), serve)
        return tuple(json.loads(conf.get_json(k)) for k in ("listen/endpoints", "connect/endpoints", "mode"))

    bare, router = tmp_path / "bare.json5", tmp_path / "router.json5"
    bare.write_text('{queries_default_timeout: 5000}')
    router.write_text('{mode: "client", connect: {endpoints: ["tcp/127.0.0.1:7000"]}}')
    assert endpoints("simulate", "--zenoh-config", str(bare))[:2] == ([], ["tcp/127.0.0.1:7447"])
    assert endpoints("simulate", "--zenoh-config", str(router)) == ([], ["tcp/127.0.0.1:7000"], "client")
    assert endpoints("run", "--zenoh-config", str(bare), serve=True)[0] == ["tcp/127.0.0.1:7447"]
    tls = ["--tls-cert", f"{pki}/monitor.pem", "--tls-key", f"{pki}/monitor.key", "--tls-ca", f"{pki}/ca.pem"]
    acl = ["--users-file", f"{pki}/users.txt", "--acl"]
    assert endpoints("run", *tls, *acl, serve=True) == (["tls/127.0.0.1:7447"], [], "router")
