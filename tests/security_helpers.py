"""Certificates made here (trustme) and the real CLI, for the security and session-error tests."""

import subprocess
import sys
from pathlib import Path

import pytest
import trustme

from monitor.live.transport import Security

PW = {"monitor": "m0nitor-pw", "sensor": "s3nsor-pw"}

@pytest.fixture(scope="module", name="pki")
def pki_fixture(tmp_path_factory):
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


def cli(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_one_line(proc: subprocess.CompletedProcess, *words: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in proc.stderr
    assert ".rs:" not in lines[0]  # Zenoh's Rust source locations are left out
    for w in words:
        assert w in lines[0], lines[0]
