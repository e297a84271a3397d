"""Throw-away or site certificates for the network's mutual TLS: one CA, one key and certificate per agent.

Zenoh's access control names a TLS peer by its certificate's common name,
so each agent (camera-A, robot-r1, operator ...) gets its own certificate
with that name; the shipped `configs/network/zenoh-secure.json5` lists
which names may publish what. The certificates serve both ends of a link
(mutual TLS: listening and connecting), so they carry both the server and
the client extended key usage, and the hosts they are reached at as SANs.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
from collections.abc import Iterable
from pathlib import Path

DEFAULT_HOSTS = ("localhost", "127.0.0.1")


def _name(cn: str):
    from cryptography import x509
    from cryptography.x509.oid import NameOID
    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "robot network"),
                      x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write_key(path: Path, key) -> None:
    from cryptography.hazmat.primitives import serialization
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    path.chmod(0o600)


def _san(hosts: Iterable[str]):
    from cryptography import x509
    out = []
    for h in hosts:
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            out.append(x509.DNSName(h))
    return x509.SubjectAlternativeName(out)


def make_certs(directory: Path | str, names: Iterable[str], hosts: Iterable[str] = DEFAULT_HOSTS,
               days: int = 365, ca_name: str = "robot network CA") -> dict[str, tuple[Path, Path]]:
    """Write ca.pem (+ ca-key.pem) and NAME-cert.pem / NAME-key.pem per name into `directory`.

    Returns {name: (certificate, key)}; the CA's own pair is under the key "ca".
    Why a fresh CA: a site's agents must trust exactly their own CA, not the
    public web's, so a peer with any other certificate is refused.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID

    names = list(names)
    if not names:
        raise ValueError("make_certs: expected at least one agent name")
    hosts = list(hosts)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    now = dt.datetime.now(dt.timezone.utc) - dt.timedelta(minutes=5)
    until = now + dt.timedelta(days=days)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(_name(ca_name)).issuer_name(_name(ca_name))
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now).not_valid_after(until)
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                       content_commitment=False, key_encipherment=False, data_encipherment=False,
                                       key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
          .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), critical=False)
          .sign(ca_key, hashes.SHA256()))
    from cryptography.hazmat.primitives import serialization
    out: dict[str, tuple[Path, Path]] = {"ca": (d / "ca.pem", d / "ca-key.pem")}
    (d / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    _write_key(d / "ca-key.pem", ca_key)
    for n in names:
        if not n or "/" in n or n == "ca":
            raise ValueError(f"make_certs: agent name {n!r} must be non-empty, not 'ca', without '/'")
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (x509.CertificateBuilder().subject_name(_name(n)).issuer_name(ca.subject)
                .public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(now).not_valid_after(until)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=False, crl_sign=False,
                                             content_commitment=False, key_encipherment=False, data_encipherment=False,
                                             key_agreement=False, encipher_only=False, decipher_only=False),
                               critical=True)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                      ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
                .add_extension(_san(hosts), critical=False)
                .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()),
                               critical=False)
                .sign(ca_key, hashes.SHA256()))
        cpath, kpath = d / f"{n}-cert.pem", d / f"{n}-key.pem"
        cpath.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        _write_key(kpath, key)
        out[n] = (cpath, kpath)
    return out


def secure_session_config(config_file: Path | str, certs: Path | str, name: str,
                          listen: list[str] | None = None, connect: list[str] | None = None,
                          access_control: bool = True):
    """The deployment's Zenoh config (TLS + access control) with agent `name`'s files from `certs`.

    The rules and subjects stay the file's own; only the certificate paths and
    endpoints are set, so what runs is what ships.
    """
    import json

    import zenoh

    c = Path(certs)
    conf = zenoh.Config.from_file(str(config_file))
    conf.insert_json5("scouting/multicast/enabled", "false")
    tls = {"root_ca_certificate": c / "ca.pem", "listen_private_key": c / f"{name}-key.pem",
           "listen_certificate": c / f"{name}-cert.pem", "connect_private_key": c / f"{name}-key.pem",
           "connect_certificate": c / f"{name}-cert.pem"}
    for k, p in tls.items():
        conf.insert_json5(f"transport/link/tls/{k}", json.dumps(str(p)))
    conf.insert_json5("listen/endpoints", json.dumps(listen or []))
    conf.insert_json5("connect/endpoints", json.dumps(connect or []))
    if not access_control:
        conf.insert_json5("access_control/enabled", "false")
    return conf
