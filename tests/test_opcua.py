"""The control room's OPC UA server (``monitor run --opcua``) against a real daemon on real Zenoh.

An ``asyncua`` client browses the screens, reads the typed variables, subscribes to data
changes and to the alert events, and sees them change when the simulated screen's spring
group B weakens.
"""

import asyncio
import math
import socket
import subprocess
import sys
import threading
from datetime import datetime, timezone

from asyncua import Client, ua

from monitor.live.opcua_space import EVENT_TYPE, NAMESPACE
from monitor.live.opcua_view import OpcUaView
from monitor.live.publisher import stream
from monitor.live.transport import free_port
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario

from .zenoh_helpers import live_monitor

T0 = 1765000000.0
TYPES = {"State": ua.VariantType.String, "Location": ua.VariantType.String, "Health": ua.VariantType.Double,
         "AlertLevel": ua.VariantType.String, "LastDataTime": ua.VariantType.DateTime}


class Changes:
    """asyncua subscription handler: every data change and event, kept."""

    def __init__(self, names: dict[ua.NodeId, str]):
        self.names, self.values, self.events = names, {n: [] for n in names.values()}, []

    def datachange_notification(self, node, val, data):
        self.values[self.names[node.nodeid]].append(val)

    def event_notification(self, event):
        self.events.append(event)


async def _wait(predicate, timeout: float = 40.0) -> None:
    async with asyncio.timeout(timeout):
        while not await predicate():
            await asyncio.sleep(0.2)


async def _control_room(url: str) -> tuple[dict, Changes, list]:
    async with Client(url) as c:
        idx = await c.get_namespace_index(NAMESPACE)
        folder = await c.nodes.objects.get_child(f"{idx}:Screens")

        async def screen_seen() -> bool:
            return bool(await folder.get_children())

        await _wait(screen_seen)
        (screen,) = await folder.get_children()
        assert (await screen.read_browse_name()).Name == "b65"
        variables = {(await v.read_browse_name()).Name: v for v in await screen.get_children()}
        first = {}
        for name, v in variables.items():
            dv = await v.read_data_value()
            assert dv.Value.VariantType == TYPES[name], name
            first[name] = dv.Value.Value
        changes = Changes({v.nodeid: n for n, v in variables.items()})
        sub = await c.create_subscription(200, changes)
        await sub.subscribe_data_change(list(variables.values()))
        etype = await c.nodes.base_event_type.get_child(f"{idx}:{EVENT_TYPE}")
        await sub.subscribe_events(c.nodes.server, etype)

        async def alarmed() -> bool:
            return "alarm" in changes.values["AlertLevel"] and any(e.Level == "alarm" for e in changes.events)

        await _wait(alarmed)
        by_node = await c.get_node(f"ns={idx};s=b65.Location").read_value()  # by node id, without browsing
        await sub.delete()
    return first, changes, [by_node]


def test_control_room_sees_health_and_alert_level_change_when_a_spring_weakens(tmp_path):
    sc = Scenario(screen_id="b65", duration_s=50, fault_group="B", fault_health=0.65, onset_s=20, seed=1, t0=T0)
    url = f"opc.tcp://127.0.0.1:{free_port()}"
    view = OpcUaView(url)
    with live_monitor(tmp_path, sinks=[view]) as (mon, s):
        sender = threading.Thread(target=stream, args=(s, ScreenModel(), [sc]), kwargs={"speed": 4.0})
        sender.start()
        try:
            first, changes, (location,) = asyncio.run(_control_room(url))
        finally:
            sender.join()
    assert not any(t.name == "opcua-server" and t.is_alive() for t in threading.enumerate())
    # first read: the screen as it started (no alert; data time within the stream)
    assert first["AlertLevel"] == "none"
    assert T0 <= first["LastDataTime"].replace(tzinfo=timezone.utc).timestamp() <= T0 + sc.duration_s
    # data changes: healthy, then the weakened group's health, and the alert level raised
    health = [h for h in changes.values["Health"] if not math.isnan(h)]
    assert any(h >= 0.95 for h in health) and 0.55 < health[-1] < 0.75
    assert changes.values["AlertLevel"][0] == "none" and changes.values["AlertLevel"][-1] == "alarm"
    assert "faulty" in changes.values["State"] and location == "B"
    times = changes.values["LastDataTime"]
    assert times == sorted(times) and isinstance(times[-1], datetime)
    # events: the raises, with the alert's fields
    spring = [e for e in changes.events if e.Kind == "spring_fault"]
    assert spring and {e.Location for e in spring} == {"B"} and all(e.Active for e in spring)
    assert {e.Level for e in spring} >= {"alarm"} and {e.SourceName for e in spring} == {"b65"}
    assert max(e.Severity for e in spring) == 700 and "spring group B" in spring[-1].Message.Text


def test_run_opcua_flags_are_one_line_errors(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for args, says in ((["--opcua", f"opc.tcp://127.0.0.1:{port}"], "address already in use"),
                           (["--opcua", "http://127.0.0.1:4840"], "expected opc.tcp://HOST:PORT"),
                           (["--opcua", "opc.tcp://127.0.0.1:70000"], "port from 1 to 65535"),
                           (["--opcua-cert", "c.pem"], "go together"),
                           (["--opcua", f"opc.tcp://127.0.0.1:{free_port()}", "--opcua-cert", str(tmp_path / "none.pem"),
                             "--opcua-key", str(tmp_path / "none.key")], "none.pem: no such file")):
            r = subprocess.run([sys.executable, "-m", "monitor", "run", "--no-record", "--listen", "tcp/127.0.0.1:0",
                                *args], capture_output=True, text=True, timeout=60)
            assert r.returncode == 2, r.stderr
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and "--opcua" in lines[0], r.stderr
            assert says.lower() in lines[0].lower(), lines[0]


def _certificate(tmp_path, name: str, uri: str, use) -> tuple:
    """A self-signed OPC UA application certificate (cryptography, through asyncua's generator), PEM files."""
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import Encoding
    from asyncua.crypto.cert_gen import dump_private_key_as_pem, generate_private_key, generate_self_signed_app_certificate

    key = generate_private_key()
    cert = generate_self_signed_app_certificate(key, name, {}, [x509.UniformResourceIdentifier(uri),
                                                                 x509.DNSName("localhost")], extended=[use])
    cert_path, key_path = tmp_path / f"{name}.pem", tmp_path / f"{name}-key.pem"  # asyncua reads PEM by the name
    cert_path.write_bytes(cert.public_bytes(Encoding.PEM))
    key_path.write_bytes(dump_private_key_as_pem(key))
    return cert_path, key_path


def test_signed_and_encrypted_only_with_a_certificate(tmp_path):
    from cryptography.x509.oid import ExtendedKeyUsageOID
    from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256

    from monitor.live.opcua_view import APPLICATION_URI
    from monitor.records import Alert

    server_cert, server_key = _certificate(tmp_path, "monitor", APPLICATION_URI, ExtendedKeyUsageOID.SERVER_AUTH)
    client_cert, client_key = _certificate(tmp_path, "scada", "urn:scada:client", ExtendedKeyUsageOID.CLIENT_AUTH)
    url = f"opc.tcp://127.0.0.1:{free_port()}"
    view = OpcUaView(url, server_cert, server_key, period_s=0.2)
    view.on_outputs([Alert("s1", T0, "spring_fault", "warning", True, "C", "discharge", 0.85, "spring group C")])

    async def secure() -> tuple[list, str]:
        c = Client(url)
        await c.set_security(SecurityPolicyBasic256Sha256, str(client_cert), str(client_key),
                             server_certificate=str(server_cert), mode=ua.MessageSecurityMode.SignAndEncrypt)
        async with c:
            idx = await c.get_namespace_index(NAMESPACE)
            node = c.get_node(f"ns={idx};s=s1.AlertLevel")
            await _wait(lambda: _is(node, "warning"), 10)
            endpoints = await c.get_endpoints()
            return [(e.SecurityPolicyUri.rsplit("#", 1)[-1], e.SecurityMode) for e in endpoints], await node.read_value()

    async def plain() -> str:
        try:
            async with Client(url, timeout=5) as c:
                return str(await c.nodes.server.read_browse_name())
        except Exception as exc:  # noqa: BLE001 - what a client without security gets
            return f"refused: {type(exc).__name__}"

    try:
        endpoints, level = asyncio.run(secure())
        unsecured = asyncio.run(plain())
    finally:
        view.close()
    assert endpoints == [("Basic256Sha256", ua.MessageSecurityMode.SignAndEncrypt)]
    assert level == "warning"
    assert unsecured.startswith("refused")


async def _is(node, value) -> bool:
    try:
        return await node.read_value() == value
    except ua.UaStatusCodeError:  # not made yet: the first update comes within a period
        return False


def test_alert_level_stays_while_another_sensor_of_the_screen_is_still_faulty():
    from monitor.records import Alert

    url = f"opc.tcp://127.0.0.1:{free_port()}"
    view = OpcUaView(url, period_s=0.2)

    def sensor(name: str, active: bool) -> Alert:
        return Alert("s1", T0, "sensor_fault", "warning", active, name, None, None, f"sensor {name}")

    # s1: two sensors faulty, one of them clears; then s2's alert, written after s1's last value
    view.on_outputs([sensor("feed-left", True), sensor("feed-right", True), sensor("feed-right", False)])
    view.on_outputs([Alert("s2", T0, "spring_fault", "alarm", True, "B", "feed", 0.6, "spring group B")])

    async def levels() -> tuple[str, str]:
        async with Client(url) as c:
            idx = await c.get_namespace_index(NAMESPACE)
            await _wait(lambda: _is(c.get_node(f"ns={idx};s=s2.AlertLevel"), "alarm"), 10)
            return (await c.get_node(f"ns={idx};s=s1.AlertLevel").read_value(),
                    await c.get_node(f"ns={idx};s=s2.AlertLevel").read_value())

    try:
        got = asyncio.run(levels())
    finally:
        view.close()
    assert got == ("warning", "alarm")  # feed-left's sensor fault is still active
