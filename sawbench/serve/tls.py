"""HTTPS for a tablet on the lab network: the campaign's own certificate authority and server certificate.

A browser keeps the forms offline (a service worker) only in a *secure context*: HTTPS, or
``http://localhost`` / ``http://127.0.0.1`` on the device itself. A tablet that opens
``http://192.0.2.10:8080/`` gets the forms and the queue, but not the offline pages. So
``serve --https`` makes, once per campaign folder (``.sawbench-tls/``, readable by its owner
only):

- a certificate authority for this campaign alone (``ca.crt``, its key ``ca.key``), to install
  once on each tablet (served at ``/tls/ca.crt``; its SHA-256 fingerprint is printed to check);
- a server certificate signed by it for this machine's addresses, made again (by the same
  authority, so the tablets keep trusting it) when an address is added or it is due to expire.

A self-signed certificate the browser is merely told to accept is not enough: Chrome refuses
service workers on a page with a certificate error. Drawn with the ``cryptography`` package
(the serve extra), elliptic-curve P-256 keys.
"""
from __future__ import annotations

import datetime as dt
import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import CampaignError, NotAvailable

TLS_FOLDER = ".sawbench-tls"
#: Days a server certificate is valid (below the 398 of browsers' rules and the 825 of iOS's), and how
#: many days before its end it is made again.
SERVER_DAYS, RENEW_DAYS = 397, 30
CA_DAYS = 3650


@dataclass(frozen=True)
class TlsFiles:
    """What uvicorn needs, and what a tablet installs."""

    cert: Path          # the server certificate (its chain: the server's, then the authority's)
    key: Path
    ca: Path | None     # the campaign's authority (None: a lab's own certificate was given)
    fingerprint: str    # SHA-256 of the authority's certificate (of the server's for a lab's own), AB:CD:...


def _x509():
    try:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec
        from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
    except ImportError:
        raise NotAvailable("sawbench serve --https", "serve") from None
    return x509, hashes, serialization, ec, ExtendedKeyUsageOID, NameOID


def fingerprint(cert_pem: bytes) -> str:
    """The SHA-256 fingerprint of a PEM certificate, as phones and browsers show it (``AB:CD:...``)."""
    x509, hashes, *_ = _x509()
    digest = x509.load_pem_x509_certificate(cert_pem).fingerprint(hashes.SHA256())
    return ":".join(f"{b:02X}" for b in digest)


def _write_private(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.chmod(tmp, 0o600)
    os.replace(tmp, path)


def _names(hosts: list[str]) -> tuple[list, list]:
    x509 = _x509()[0]
    dns, ips = [], []
    for h in dict.fromkeys(h.strip().strip("[]") for h in hosts if h and h.strip()):
        try:
            addr = ipaddress.ip_address(h)
        except ValueError:
            dns.append(x509.DNSName(h))
            continue
        if not addr.is_unspecified:
            ips.append(x509.IPAddress(addr))
    return dns, ips


def _authority(folder: Path, campaign_id: str):
    """The campaign's authority (key, certificate), made on first use."""
    x509, hashes, serialization, ec, _, NameOID = _x509()
    key_path, cert_path = folder / "ca.key", folder / "ca.crt"
    if key_path.exists() and cert_path.exists():
        try:
            return (serialization.load_pem_private_key(key_path.read_bytes(), None),
                    x509.load_pem_x509_certificate(cert_path.read_bytes()))
        except ValueError as exc:
            raise CampaignError(f"{folder}: unreadable TLS authority ({exc}); delete the folder to make a new one "
                                "(every tablet then needs the new ca.crt)") from None
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"sawbench campaign {campaign_id} (local authority)")])
    now = dt.datetime.now(dt.timezone.utc)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now - dt.timedelta(minutes=5))
            .not_valid_after(now + dt.timedelta(days=CA_DAYS))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                         data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                         crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))
    _write_private(key_path, key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()))
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return key, cert


def _server_is_current(path: Path, ca, dns: list, ips: list) -> bool:
    x509 = _x509()[0]
    if not path.exists():
        return False
    try:
        cert = x509.load_pem_x509_certificates(path.read_bytes())[0]
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except (ValueError, x509.ExtensionNotFound):
        return False
    left = cert.not_valid_after_utc - dt.datetime.now(dt.timezone.utc)
    return (cert.issuer == ca.subject and left > dt.timedelta(days=RENEW_DAYS)
            and set(dns + ips) <= set(san))


def campaign_tls(campaign_dir: str | Path, campaign_id: str, hosts: list[str]) -> TlsFiles:
    """The campaign's authority and a server certificate for ``hosts`` (names and addresses), made as needed."""
    x509, hashes, serialization, ec, ExtendedKeyUsageOID, NameOID = _x509()
    folder = Path(campaign_dir) / TLS_FOLDER
    folder.mkdir(mode=0o700, exist_ok=True)
    ca_key, ca = _authority(folder, campaign_id)
    dns, ips = _names(hosts + ["localhost", "127.0.0.1", "::1"])
    cert_path, key_path = folder / "server.crt", folder / "server.key"
    if not (_server_is_current(cert_path, ca, dns, ips) and key_path.exists()):
        key = ec.generate_private_key(ec.SECP256R1())
        now = dt.datetime.now(dt.timezone.utc)
        subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "sawbench serve")])
        cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(ca.subject).public_key(key.public_key())
                .serial_number(x509.random_serial_number()).not_valid_before(now - dt.timedelta(minutes=5))
                .not_valid_after(now + dt.timedelta(days=SERVER_DAYS))
                .add_extension(x509.SubjectAlternativeName(dns + ips), critical=False)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
                .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
                .sign(ca_key, hashes.SHA256()))
        _write_private(key_path, key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                                   serialization.NoEncryption()))
        cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM) + ca.public_bytes(serialization.Encoding.PEM))
    ca_path = folder / "ca.crt"
    return TlsFiles(cert=cert_path, key=key_path, ca=ca_path, fingerprint=fingerprint(ca_path.read_bytes()))


def own_tls(cert: str | Path, key: str | Path) -> TlsFiles:
    """A lab's own certificate and key (e.g. from the institution's authority), checked to be readable."""
    cert, key = Path(cert), Path(key)
    for p, what in ((cert, "--tls-cert"), (key, "--tls-key")):
        if not p.is_file():
            raise CampaignError(f"{what} {p}: no such file")
    try:
        fp = fingerprint(cert.read_bytes())
    except ValueError as exc:
        raise CampaignError(f"--tls-cert {cert}: not a PEM certificate ({exc})") from None
    return TlsFiles(cert=cert, key=key, ca=None, fingerprint=fp)
