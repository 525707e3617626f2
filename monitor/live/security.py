"""Zenoh's own access control for the monitor: mutual TLS, user/password, and an ACL.

A :class:`Security` names the files; :func:`apply_security` writes Zenoh's config keys
(``transport/link/tls``, ``transport/auth/usrpwd``, ``access_control``). Every file is checked
before the session opens, so a missing or unreadable one is one line naming its option.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from ..constants import valid_screen_id
from ..errors import MonitorError
from ..user_files import read_user_text

__all__ = ["Security", "SessionError", "apply_security", "acl_config", "MONITOR_USER", "SENSOR_USER"]

MONITOR_USER = "monitor"  # monitor rights: read features/alerts, query status/commission
SENSOR_USER = "sensor"  # sensor rights: publish <prefix>/<id>/centroid and accel only


class SessionError(MonitorError):
    """A Zenoh session that cannot be configured or opened (endpoint, file, port, router)."""


@dataclass(frozen=True)
class Security:
    """Credentials of a session. TLS: a certificate and key of this node, the CA that signs the
    others (both ends present certificates: mutual TLS). Auth: this node's user and password,
    and (a listening monitor) the file of accepted ``user:password`` lines. ``acl_prefix``: the
    monitor's access control for that key prefix."""

    tls_cert: Path | None = None
    tls_key: Path | None = None
    tls_ca: Path | None = None
    user: str | None = None
    password_file: Path | None = None
    users_file: Path | None = None
    acl_prefix: str | None = None

    @property
    def tls(self) -> bool:
        return any((self.tls_cert, self.tls_key, self.tls_ca))


def _check_file(path: Path, option: str, pem: bool = False) -> str:
    text = read_user_text(path, f"{option} {path}", SessionError)
    if pem and "-----BEGIN " not in text:
        raise SessionError(f"{option} {path}: not a PEM file (no -----BEGIN line)")
    return text


def _password(sec: Security) -> str:
    if sec.password_file is None:
        raise SessionError("--user needs --password-file (a file whose first line is the password)")
    lines = _check_file(sec.password_file, "--password-file").splitlines()
    if not lines or not lines[0].strip():
        raise SessionError(f"--password-file {sec.password_file}: empty")
    return lines[0].strip()


def _users(path: Path) -> list[str]:
    names = []
    for n, line in enumerate(_check_file(path, "--users-file").splitlines(), 1):
        if line.strip() and ":" not in line:
            raise SessionError(f"--users-file {path}:{n}: expected user:password")
        if line.strip():
            names.append(line.split(":", 1)[0].strip())
    return names


def apply_security(conf: zenoh.Config, sec: Security) -> None:
    """Write the TLS, user/password and ACL keys of ``sec`` into ``conf``."""
    put = conf.insert_json5
    if sec.tls:
        if not (sec.tls_cert and sec.tls_key and sec.tls_ca):
            raise SessionError("mutual TLS needs all three of --tls-cert, --tls-key and --tls-ca")
        for path, option in ((sec.tls_cert, "--tls-cert"), (sec.tls_key, "--tls-key"), (sec.tls_ca, "--tls-ca")):
            _check_file(path, option, pem=True)
        for k, v in {"root_ca_certificate": sec.tls_ca, "listen_certificate": sec.tls_cert,
                     "listen_private_key": sec.tls_key, "connect_certificate": sec.tls_cert,
                     "connect_private_key": sec.tls_key}.items():
            put(f"transport/link/tls/{k}", json.dumps(str(v)))
        put("transport/link/tls/enable_mtls", "true")
        put("transport/link/protocols", '["tls"]')
    if sec.user:
        put("transport/auth/usrpwd/user", json.dumps(sec.user))
        put("transport/auth/usrpwd/password", json.dumps(_password(sec)))
    elif sec.password_file:
        raise SessionError("--password-file needs --user")
    users = _users(sec.users_file) if sec.users_file else []
    if sec.users_file:
        put("transport/auth/usrpwd/dictionary_file", json.dumps(str(sec.users_file)))
    if sec.acl_prefix is not None:
        if not sec.users_file:
            raise SessionError("--acl needs --users-file (the users it grants rights to)")
        screens = [u[len(SENSOR_USER) + 1:] for u in users if u.startswith(SENSOR_USER + "-")]
        put("access_control", json.dumps(acl_config(sec.acl_prefix, [s for s in screens if valid_screen_id(s)])))


def _rule(rule_id: str, flows: list[str], messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": flows, "messages": messages, "key_exprs": keys}


def acl_config(prefix: str, screen_sensors: Sequence[str] = ()) -> dict[str, Any]:
    """The monitor's ``access_control``: everything is denied but what each role needs.

    The monitor itself is the router every other node connects to; its own session is not a
    remote face, so it publishes features and alerts and answers queries unhindered. The user
    ``sensor`` may only put ``<prefix>/*/centroid`` and ``<prefix>/*/accel``; the user ``monitor``
    (dashboards, ``monitor commission``) may subscribe to the monitor's outputs and query
    ``status`` and ``commission``. Nobody else may publish features or alerts, or answer queries.
    A user ``sensor-<id>`` (one of ``screen_sensors``) may only put ``<prefix>/<id>/centroid``
    and ``accel``: a sensor confined to its own screen.
    """
    data = [f"{prefix}/*/centroid", f"{prefix}/*/accel"]
    outputs = [f"{prefix}/*/features", f"{prefix}/*/alerts"]
    queries = [f"{prefix}/*/status", f"{prefix}/*/commission"]
    rules = [
        _rule("sensor-put", ["ingress"], ["put"], data),
        _rule("sensor-matching", ["egress"], ["declare_subscriber"], data),
        _rule("monitor-subscribe", ["ingress"], ["declare_subscriber"], outputs),
        _rule("monitor-receive", ["egress"], ["put"], outputs),
        _rule("monitor-query", ["ingress"], ["query"], queries),
        _rule("monitor-reply", ["egress"], ["reply", "declare_queryable"], queries),
    ]
    subjects = [{"id": "sensors", "usernames": [SENSOR_USER]}, {"id": "monitors", "usernames": [MONITOR_USER]}]
    policies = [{"rules": ["sensor-put", "sensor-matching"], "subjects": ["sensors"]},
                {"rules": ["monitor-subscribe", "monitor-receive", "monitor-query", "monitor-reply"],
                 "subjects": ["monitors"]}]
    for sid in screen_sensors:
        rules.append(_rule(f"put-{sid}", ["ingress"], ["put"], [f"{prefix}/{sid}/centroid", f"{prefix}/{sid}/accel"]))
        subjects.append({"id": f"sensor-{sid}", "usernames": [f"{SENSOR_USER}-{sid}"]})
        policies.append({"rules": [f"put-{sid}", "sensor-matching"], "subjects": [f"sensor-{sid}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}
