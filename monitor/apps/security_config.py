"""``python -m monitor security-config --out DIR``: everything a plant needs for mutual TLS,
user/password authentication and the monitor's ACL, and the exact commands that use it.

It writes a private CA, certificates it signed for the monitor, the sensors and the dashboards,
random passwords for the users ``monitor``, ``sensor`` (and ``sensor-<id>``, confined to one
screen, for each ``--screen``), the monitor's users file, and a Zenoh
JSON5 config for sensors that are not this program. Existing files are never overwritten.
"""

from __future__ import annotations

import argparse
import datetime
import ipaddress
import json
import os
import secrets
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import MonitorError
from ..live.security import MONITOR_USER, SENSOR_USER
from .argtypes import host_name, integer, is_ip, screen_id
from .argtypes import path as path_type

__all__ = ["write_security_config", "add_security_config"]

MAX_DAYS = 36500  # a century: certificates valid longer overflow the dates X.509 can hold
ROLES = {"monitor": "the monitor daemon", "sensor": "sensors and simulators", "dashboard": "dashboards, commission"}


def _crypto() -> Any:
    try:
        from cryptography import x509
    except ImportError:
        raise MonitorError("security-config needs the cryptography package: "
                           "pip install 'vibscreen-monitor[security]'") from None
    return x509


def _name(x509: Any, cn: str) -> Any:
    return x509.Name([x509.NameAttribute(x509.oid.NameOID.COMMON_NAME, cn)])


def _cert(subject: str, key: Any, issuer: tuple[str, Any] | None, hosts: list[str], days: int) -> Any:
    from cryptography.hazmat.primitives import hashes

    x509 = _crypto()
    now = datetime.datetime.now(datetime.timezone.utc)
    ca_name, ca_key = issuer or (subject, key)
    b = (x509.CertificateBuilder().subject_name(_name(x509, subject)).issuer_name(_name(x509, ca_name))
         .public_key(key.public_key()).serial_number(x509.random_serial_number())
         .not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(now + datetime.timedelta(days=days))
         .add_extension(x509.BasicConstraints(ca=issuer is None, path_length=None), critical=True))
    if issuer is not None:
        sans = [x509.IPAddress(ipaddress.ip_address(h)) if is_ip(h) else x509.DNSName(h) for h in hosts]
        b = b.add_extension(x509.SubjectAlternativeName(sans), critical=False)
    return b.sign(ca_key, hashes.SHA256())


def _write(path: Path, data: bytes, secret: bool = False) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600 if secret else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _pem(key: Any) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                   serialization.NoEncryption()))


def write_security_config(out: Path, hosts: list[str], port: int = 7447, days: int = 1825,
                          screens: Sequence[str] = ()) -> list[str]:
    """Write the files into ``out`` (new, or empty of them); returns the commands that use them.
    Each of ``screens`` (ids as ``--screen``'s type checks them) gets its own user ``sensor-<id>``,
    allowed to publish for that screen only."""
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    users = [MONITOR_USER, SENSOR_USER, *dict.fromkeys(f"{SENSOR_USER}-{sid}" for sid in screens)]
    names = ["ca.pem", "ca.key", "users.txt", "sensor.json5"] + [f"{r}.{e}" for r in ROLES for e in ("pem", "key")] \
        + [f"{u}.pw" for u in users]
    taken = [n for n in names if (out / n).exists()]
    if taken:
        raise MonitorError(f"--out {out}: {', '.join(taken)} already there (never overwritten; choose a new folder)")
    out.mkdir(parents=True, exist_ok=True)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = _cert("vibscreen monitor CA", ca_key, None, [], days)
    _write(out / "ca.pem", ca.public_bytes(serialization.Encoding.PEM))
    _write(out / "ca.key", _pem(ca_key), secret=True)
    for role in ROLES:
        key = ec.generate_private_key(ec.SECP256R1())
        _write(out / f"{role}.pem", _cert(role, key, ("vibscreen monitor CA", ca_key), hosts, days)
               .public_bytes(serialization.Encoding.PEM))
        _write(out / f"{role}.key", _pem(key), secret=True)
    passwords = {u: secrets.token_urlsafe(18) for u in users}
    _write(out / "users.txt", "".join(f"{u}:{p}\n" for u, p in passwords.items()).encode(), secret=True)
    for user, pw in passwords.items():
        _write(out / f"{user}.pw", (pw + "\n").encode(), secret=True)
    endpoint = f"tls/[{hosts[0]}]:{port}" if ":" in hosts[0] else f"tls/{hosts[0]}:{port}"  # IPv6 in brackets
    _write(out / "sensor.json5", _sensor_json5(out.resolve(), endpoint, passwords[SENSOR_USER]).encode(), secret=True)
    return _commands(out, endpoint) + [
        f"python -m monitor simulate --screen {sid} --connect {endpoint} {_creds(out, 'sensor', f'sensor-{sid}')}"
        for sid in dict.fromkeys(screens)]


def _sensor_json5(out: Path, endpoint: str, password: str) -> str:
    """A Zenoh config for a sensor that is not this program (zenohd, zenoh-c, zenoh-pico, ...)."""
    tls = {"root_ca_certificate": str(out / "ca.pem"), "connect_certificate": str(out / "sensor.pem"),
           "connect_private_key": str(out / "sensor.key"), "enable_mtls": True}
    conf = {"mode": "client", "connect": {"endpoints": [endpoint]}, "scouting": {"multicast": {"enabled": False}},
            "transport": {"link": {"protocols": ["tls"], "tls": tls},
                          "auth": {"usrpwd": {"user": SENSOR_USER, "password": password}}}}
    return "// a sensor's Zenoh config (python -m monitor security-config)\n" + json.dumps(conf, indent=2) + "\n"


def _creds(out: Path, role: str, user: str) -> str:
    return (f"--tls-cert {out}/{role}.pem --tls-key {out}/{role}.key --tls-ca {out}/ca.pem "
            f"--user {user} --password-file {out}/{user}.pw")


def _commands(out: Path, endpoint: str) -> list[str]:
    return [f"python -m monitor run --listen {endpoint} --tls-cert {out}/monitor.pem --tls-key {out}/monitor.key "
            f"--tls-ca {out}/ca.pem --users-file {out}/users.txt --acl",
            f"python -m monitor simulate --connect {endpoint} {_creds(out, 'sensor', SENSOR_USER)}",
            f"python -m monitor commission SCREEN --connect {endpoint} {_creds(out, 'dashboard', MONITOR_USER)}"]


def cmd_security_config(args: argparse.Namespace) -> int:
    hosts = args.host or ["127.0.0.1", "localhost"]
    commands = write_security_config(Path(args.out), hosts, args.port, args.days, args.screen or ())
    print(f"wrote the CA, certificates for {', '.join(ROLES)}, passwords and users to {args.out} "
          f"(keep ca.key and the .key/.pw files private)", file=sys.stderr)
    for line in commands:
        print(line)
    return 0


def add_security_config(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("security-config", help="certificates, passwords and the commands for mutual TLS + ACL")
    p.add_argument("--out", type=path_type, required=True,
                   help="folder to write into (existing files are never overwritten)")
    p.add_argument("--host", action="append", type=host_name,
                   help="name or IP sensors use to reach the monitor (repeatable; default 127.0.0.1 and localhost)")
    p.add_argument("--port", type=integer(1, 65535), default=7447, help="the monitor's TLS port (default 7447)")
    p.add_argument("--days", type=integer(1, MAX_DAYS), default=1825,
                   help=f"certificate validity, days (default 1825, at most {MAX_DAYS})")
    p.add_argument("--screen", action="append", metavar="ID", type=screen_id,
                   help="also a user sensor-ID that may publish for screen ID only (repeatable)")
    p.set_defaults(func=cmd_security_config)
