"""TLS material of a multi-host deployment: a CA and one certificate per host router (``cryptography``).

``pinswarm deploy certs DIR --deploy FILE`` (:func:`write_bundle`) writes::

    DIR/ca.pem, DIR/ca.key         the deployment's CA (keep ca.key off the hosts: it signs new hosts)
    DIR/<host>/ca.pem              the CA certificate, to verify the other routers
    DIR/<host>/router.pem, .key    this host's router certificate: CN ``router-<host>``, SubjectAltName =
                                   the address of its ``router`` endpoint (IP or DNS name), usable for
                                   serving (listen) and as a client (connect), so links are mutual TLS
    DIR/<host>/router-secret.json  this router's password when it dials the world host's router, and on
                                   the world host the passwords of every router that dials it
    DIR/<host>/router.json5        the zenoh router config of this host (endpoints and TLS), for reading
                                   or for a router started by hand

Every private file is mode 0600 in a 0700 folder. Copy ``DIR/<host>/`` (only that) to host ``<host>``.
Keys are ECDSA P-256; certificates are valid for ``days`` (default 825) from now.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from pinswarm.services.credentials import IdentityError, load_identity, write_private

ROUTER_SECRET = "router-secret.json"


def router_common_name(host: str) -> str:
    """The certificate CN (and zenoh user name) of host ``host``'s router."""
    return f"router-{host}"


def _name(common_name: str) -> x509.Name:
    return x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, "pinswarm"),
            x509.NameAttribute(NameOID.COMMON_NAME, common_name),
        ]
    )


def _pem_key(key) -> str:
    return key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    ).decode()


def _pem_cert(cert: x509.Certificate) -> str:
    return cert.public_bytes(serialization.Encoding.PEM).decode()


def _alt_name(address: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(address))
    except ValueError:
        return x509.DNSName(address)


def _key_usage(signs_certificates: bool) -> x509.KeyUsage:
    """Digital signatures (ECDSA TLS handshakes); certificate and CRL signing for a CA only."""
    return x509.KeyUsage(
        digital_signature=True,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        key_cert_sign=signs_certificates,
        crl_sign=signs_certificates,
        encipher_only=False,
        decipher_only=False,
    )


def make_ca(name: str, days: int = 3650) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """A self-signed CA (may sign end-entity certificates only)."""
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(name))
        .issuer_name(_name(name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(_key_usage(signs_certificates=True), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    return cert, key


def issue(
    ca_cert: x509.Certificate, ca_key, common_name: str, addresses: list[str], days: int = 825
) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """A certificate for ``common_name`` with ``addresses`` (IPs or DNS names) as SubjectAltName, for
    both TLS server and client authentication (a router listens and dials with the same one)."""
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(common_name))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName([_alt_name(a) for a in addresses]), critical=False)
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=False,
        )
        .add_extension(_key_usage(signs_certificates=False), critical=True)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False
        )
        .sign(ca_key, hashes.SHA256())
    )
    return cert, key


def write_pair(folder: Path, stem: str, cert: x509.Certificate, key) -> tuple[Path, Path]:
    """``folder/stem.pem`` (0644) and ``folder/stem.key`` (0600)."""
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    pem = folder / f"{stem}.pem"
    pem.write_text(_pem_cert(cert))
    return pem, write_private(folder / f"{stem}.key", _pem_key(key))


def load_ca(folder: Path):
    """The CA certificate and key written by :func:`write_bundle` (to add hosts later)."""
    cert = x509.load_pem_x509_certificate((folder / "ca.pem").read_bytes())
    key = serialization.load_pem_private_key((folder / "ca.key").read_bytes(), password=None)
    return cert, key


def tls_section(host_folder: Path) -> dict:
    """zenoh's ``transport.link.tls`` for a router with the material of ``host_folder``: mutual TLS,
    the peer's name checked against its certificate's SubjectAltName when dialling."""
    return {
        "root_ca_certificate": str(host_folder / "ca.pem"),
        "listen_certificate": str(host_folder / "router.pem"),
        "listen_private_key": str(host_folder / "router.key"),
        "connect_certificate": str(host_folder / "router.pem"),
        "connect_private_key": str(host_folder / "router.key"),
        "enable_mtls": True,
        "verify_name_on_connect": True,
    }


def router_config(dep, host: str, host_folder: Path) -> dict:
    """The zenoh router config of ``host`` (its TLS listen endpoint, the world host's to dial, TLS)."""
    h = dep.hosts[host]
    cfg = {
        "mode": "router",
        "listen": {"endpoints": [h.router]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"tls": tls_section(host_folder)}},
    }
    if host != dep.world_host:
        cfg["connect"] = {"endpoints": [dep.hosts[dep.world_host].router]}
    return cfg


@dataclass(frozen=True)
class HostBundle:
    """One host's folder of a bundle, as ``pinswarm up --deploy`` reads it."""

    folder: Path
    user: str  # router-<host>: the name its router authenticates with, and its certificate's CN
    password: str
    zid: str
    world_router_id: str
    dialled_by: dict[str, str]  # on the world host: router-<h> -> password, for every other host

    @property
    def tls(self) -> dict:
        return tls_section(self.folder)


class BundleError(ValueError):
    """A host folder that is missing, incomplete or readable by others."""


def load_host_bundle(certs: Path, host: str) -> HostBundle:
    """Host ``host``'s folder ``certs/host`` of :func:`write_bundle`, checked."""
    folder = Path(certs) / host
    hint = f"make it with `pinswarm deploy certs --deploy FILE` and copy its {host}/ folder to this host"
    for name in ("ca.pem", "router.pem", "router.key", ROUTER_SECRET):
        if not (folder / name).is_file():
            raise BundleError(f"{folder / name} is missing: {hint}")
    mode = (folder / "router.key").stat().st_mode
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise BundleError(
            f"{folder / 'router.key'}: readable by others (mode {stat.S_IMODE(mode):o}); chmod 600"
        )
    try:
        doc = load_identity(folder / ROUTER_SECRET)
        if not isinstance(doc.get("id"), str) or not isinstance(doc.get("world_router_id"), str):
            raise IdentityError(f"{folder / ROUTER_SECRET}: no router ids; {hint}")
    except IdentityError as exc:
        raise BundleError(str(exc)) from None
    if doc["user"] != router_common_name(host):
        raise BundleError(f"{folder / ROUTER_SECRET} is the folder of {doc['user']}, not of host {host}")
    dialled = doc.get("dialled_by", {})
    return HostBundle(folder, doc["user"], doc["password"], doc["id"], doc["world_router_id"], dialled)


def write_bundle(dep, folder: str | os.PathLike, *, days: int = 825) -> dict[str, Path]:
    """The CA (reused if ``folder`` already has one) and every host's folder; host name -> its folder."""
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(root, 0o700)
    if (root / "ca.pem").exists() and (root / "ca.key").exists():
        ca_cert, ca_key = load_ca(root)
    else:
        ca_cert, ca_key = make_ca(f"pinswarm CA {dep.run_id}")
        write_pair(root, "ca", ca_cert, ca_key)
    passwords = {name: secrets.token_urlsafe(24) for name in dep.hosts}
    zids = {name: f"{secrets.randbits(127) | (1 << 126):x}" for name in dep.hosts}
    out = {}
    for name, h in dep.hosts.items():
        hf = root / name
        hf.mkdir(exist_ok=True, mode=0o700)
        os.chmod(hf, 0o700)
        (hf / "ca.pem").write_text(_pem_cert(ca_cert))
        cert, key = issue(ca_cert, ca_key, router_common_name(name), [h.address], days=days)
        write_pair(hf, "router", cert, key)
        secret = {"user": router_common_name(name), "password": passwords[name], "id": zids[name]}
        secret["world_router_id"] = zids[dep.world_host]
        if name == dep.world_host:
            secret["dialled_by"] = {
                router_common_name(o): pw for o, pw in passwords.items() if o != dep.world_host
            }
        write_private(hf / ROUTER_SECRET, json.dumps(secret, indent=1))
        (hf / "router.json5").write_text(
            "// generated by `pinswarm deploy certs` from "
            f"{dep.source or 'the deployment file'}; paths are relative to this folder.\n"
            "// `pinswarm up --deploy` adds a loopback listener for this host's services, user/password\n"
            "// authentication and the ACL (pinswarm.services.credentials).\n"
            + json.dumps(router_config(dep, name, Path(".")), indent=2)
            + "\n"
        )
        out[name] = hf
    return out
