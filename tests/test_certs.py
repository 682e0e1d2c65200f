"""The certificates `lanepilot certs` makes: one CA, one role each, board B named for its hosts."""

from __future__ import annotations

from pathlib import Path

from cryptography import x509
from cryptography.x509.oid import NameOID

from lanepilot.deploy.certs import ROLES, ca_file, common_name, make_certs, role_files


def test_roles_are_signed_by_the_ca_and_named(tmp_path: Path) -> None:
    make_certs(tmp_path, ["10.0.0.2", "board-b.local"])
    ca = x509.load_pem_x509_certificate(ca_file(tmp_path).read_bytes())
    for role in ROLES:
        files = role_files(tmp_path, role)
        cert = x509.load_pem_x509_certificate(files.cert.read_bytes())
        cert.verify_directly_issued_by(ca)
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == common_name(role)
        assert files.key.stat().st_mode & 0o077 == 0, "private keys must not be readable by others"
    board_b = x509.load_pem_x509_certificate(role_files(tmp_path, "board-b").cert.read_bytes())
    names = board_b.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "board-b.local" in names.get_values_for_type(x509.DNSName)
    assert [str(ip) for ip in names.get_values_for_type(x509.IPAddress)] == ["10.0.0.2"]


def test_every_role_of_the_access_control_gets_a_certificate(tmp_path: Path) -> None:
    written = {p.name for p in make_certs(tmp_path, ["board-b.local"], ["laptop.local"])}
    assert ROLES == ("board-a", "board-b", "viewer", "tuner", "operator")
    assert written == {"ca.pem", "ca.key", *(f"{r}.{ext}" for r in ROLES for ext in ("pem", "key"))}
    for role in ("viewer", "tuner", "operator"):
        cert = x509.load_pem_x509_certificate(role_files(tmp_path, role).cert.read_bytes())
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert names.get_values_for_type(x509.DNSName) == ["laptop.local", "localhost"], role
