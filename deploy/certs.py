"""``lanepilot certs``: a small CA and one certificate per role, for mutual TLS between boards.

Roles are the certificate common names the hubs' access control matches on (``access_control_dict`` in
``lanepilot.bus.session`` has the rules):

- ``board-a``: publishes frames, edges and its stages' stats and liveliness, and serves the parameters of its
  own stages (capture, preprocess); never commands, never anyone's parameter changes;
- ``board-b``: runs the command path, may do anything;
- ``viewer``: a laptop that watches (web view, ``lanepilot top``, ``param get``); only reads, never puts;
- ``tuner``: a laptop that tunes; reads like the viewer and changes parameters (``params/**``, the firmware's
  PID gains included), never steers or controls;
- ``operator``: a laptop that arms, disarms and emergency-stops the car (``lanepilot arm --connect``); reads
  like the viewer and puts on the control topic only, never steers, never changes parameters.

Board B's certificate also names the hosts it is reached by (subject alt names), so board A and the
laptops can verify they are talking to the real board B.
"""

from __future__ import annotations

import datetime
import ipaddress
import logging
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

log = logging.getLogger(__name__)

ROLES = ("board-a", "board-b", "viewer", "tuner", "operator")
CA_NAME = "lanepilot-ca"
VALID_DAYS = 3650


def common_name(role: str) -> str:
    return f"lanepilot-{role}"


@dataclass(frozen=True)
class RoleFiles:
    cert: Path
    key: Path


def role_files(out_dir: Path, role: str) -> RoleFiles:
    return RoleFiles(out_dir / f"{role}.pem", out_dir / f"{role}.key")


def ca_file(out_dir: Path) -> Path:
    return out_dir / "ca.pem"


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, "lanepilot")])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    path.chmod(0o600)


def _alt_name(host: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(host))
    except ValueError:
        return x509.DNSName(host)


def make_certs(out_dir: Path, board_b_hosts: list[str], viewer_hosts: list[str] | None = None) -> list[Path]:
    """Write ca.pem/ca.key plus a cert and key per role; existing files are replaced (a new CA each time).

    ``viewer_hosts`` (``--viewer-host``) are the laptops' names, put in both the viewer's and the tuner's
    certificate. ca.key stays on the machine that made the certificates, never on a board.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_cert = (
        x509.CertificateBuilder()
        .subject_name(_name(CA_NAME)).issuer_name(_name(CA_NAME))
        .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                     data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                     crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    written = [ca_file(out_dir), out_dir / "ca.key"]
    written[0].write_bytes(ca_cert.public_bytes(serialization.Encoding.PEM))
    _write_key(written[1], ca_key)
    laptops = [*(viewer_hosts or []), "localhost"]
    hosts = {"board-a": ["localhost"], "board-b": [*board_b_hosts, "localhost"], "viewer": laptops, "tuner": laptops,
             "operator": laptops}
    for role in ROLES:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (
            x509.CertificateBuilder()
            .subject_name(_name(common_name(role))).issuer_name(ca_cert.subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
            .add_extension(x509.SubjectAlternativeName([_alt_name(h) for h in dict.fromkeys(hosts[role])]),
                           critical=False)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                  ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .sign(ca_key, hashes.SHA256())
        )
        files = role_files(out_dir, role)
        files.cert.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        _write_key(files.key, key)
        written += [files.cert, files.key]
    log.info("wrote a CA and certificates for %s to %s", ", ".join(ROLES), out_dir)
    return written
