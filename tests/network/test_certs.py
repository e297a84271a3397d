"""The site certificates: signed by their own CA, named as the shipped ACL names them, usable at both link ends."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

cryptography = pytest.importorskip("cryptography")
from cryptography import x509  # noqa: E402
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID  # noqa: E402

from network.certs import make_certs  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _load(p: Path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(p.read_bytes())


def test_each_agent_certificate_is_issued_by_the_ca_for_both_ends_and_the_hosts(tmp_path):
    made = make_certs(tmp_path, ["camera-A"], hosts=["localhost", "127.0.0.1", "10.0.0.5"])
    ca, cert = _load(made["ca"][0]), _load(made["camera-A"][0])
    cert.verify_directly_issued_by(ca)
    assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == "camera-A"
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert san.get_values_for_type(x509.DNSName) == ["localhost"]
    assert [str(a) for a in san.get_values_for_type(x509.IPAddress)] == ["127.0.0.1", "10.0.0.5"]
    eku = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
    assert {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH} <= set(eku)
    assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert made["camera-A"][1].stat().st_mode & 0o077 == 0  # private keys readable by their owner only


def test_another_ca_does_not_vouch_for_a_certificate(tmp_path):
    mine = make_certs(tmp_path / "a", ["camera-A"])
    other = make_certs(tmp_path / "b", ["camera-A"])
    with pytest.raises(Exception):
        _load(other["camera-A"][0]).verify_directly_issued_by(_load(mine["ca"][0]))


@pytest.mark.parametrize("bad", ["", "ca", "a/b"])
def test_a_name_that_would_clash_with_the_files_is_refused(tmp_path, bad):
    with pytest.raises(ValueError, match="make_certs: agent name"):
        make_certs(tmp_path, [bad])


def test_make_certs_command_writes_exactly_the_names_the_shipped_acl_knows(tmp_path, monkeypatch, capsys):
    zenoh = pytest.importorskip("zenoh")
    from robot.cli import main
    monkeypatch.chdir(ROOT)
    assert main(["network", "configs/network/building.yaml", "--make-certs", str(tmp_path)]) == 0
    made = {p.name[:-len("-cert.pem")] for p in tmp_path.glob("*-cert.pem")}
    conf = zenoh.Config.from_file(str(ROOT / "configs/network/zenoh-secure.json5"))
    acl = {n for s in json.loads(conf.get_json("access_control/subjects")) for n in s["cert_common_names"]}
    assert made == acl
    assert "camera-A:" in capsys.readouterr().out
