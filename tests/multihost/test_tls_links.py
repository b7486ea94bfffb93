"""Mutual TLS and the cross-host ACL between two host routers, on loopback (no root needed).

Real routers started by :class:`~pinswarm.services.host_launch.HostLauncher` from a deployment file with
``tls/127.0.0.1`` endpoints and the certificates of ``pinswarm deploy certs``: sessions without a valid
certificate and plaintext ones are refused on the TLS endpoint; the linked router of host ``a`` (known by
its certificate's common name) may write host ``a``'s agent keys and nothing else.
"""

from __future__ import annotations

import time

from cryptography import x509

from pinswarm.cli.main import main
from pinswarm.protocol import encode
from pinswarm.scenario import load_scenario
from pinswarm.services.certs import load_host_bundle
from pinswarm.services.deployment import load_deployment
from pinswarm.services.host_launch import HostLauncher
from tests.distributed.helpers import free_port
from tests.multihost.tls_helpers import client_tls, foreign_identity, refused, session, ticks_seen

ALLOWED, FORGED = 444_444, 777_777


def _deployment(tmp_path, run_id="tls-lo"):
    ports = [free_port(), free_port()]
    path = tmp_path / "d.toml"
    path.write_text(
        f'run_id = "{run_id}"\nagents_per_process = 5\n'
        f'[hosts.control]\nrouter = "tls/127.0.0.1:{ports[0]}"\n'
        'services = ["world", "monitor", "operators"]\n'
        f'[hosts.a]\nrouter = "tls/127.0.0.1:{ports[1]}"\nshards = 2\n'
    )
    return path


def test_deploy_certs_writes_a_ca_and_per_host_material(tmp_path, capsys):
    path = _deployment(tmp_path)
    assert main(["deploy", "certs", "--deploy", str(path)]) == 0
    assert "copy to host a" in capsys.readouterr().out
    certs = tmp_path / "certs"
    assert (certs.stat().st_mode & 0o777) == 0o700 and (certs / "ca.key").stat().st_mode & 0o077 == 0
    for host in ("control", "a"):
        b = load_host_bundle(certs, host)
        assert b.user == f"router-{host}" and (b.folder / "router.key").stat().st_mode & 0o077 == 0
        cert = x509.load_pem_x509_certificate((b.folder / "router.pem").read_bytes())
        ca = x509.load_pem_x509_certificate((b.folder / "ca.pem").read_bytes())
        cert.verify_directly_issued_by(ca)
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert [str(ip) for ip in san.get_values_for_type(x509.IPAddress)] == ["127.0.0.1"]
        assert cert.subject.get_attributes_for_oid(x509.NameOID.COMMON_NAME)[0].value == f"router-{host}"
    hub = load_host_bundle(certs, "control")
    leaf = load_host_bundle(certs, "a")
    assert hub.dialled_by == {"router-a": leaf.password} and leaf.world_router_id == hub.zid
    assert '"enable_mtls": true' in (certs / "a" / "router.json5").read_text()
    # run again (a host added, say): the CA is kept, the hosts' material renewed
    ca_before = (certs / "ca.pem").read_bytes()
    assert main(["deploy", "certs", "--deploy", str(path)]) == 0
    assert (certs / "ca.pem").read_bytes() == ca_before
    assert load_host_bundle(certs, "a").password != leaf.password


def test_tls_endpoint_refuses_bad_certificates_and_plaintext_and_the_acl_binds_the_linked_router(tmp_path):
    path = _deployment(tmp_path)
    assert main(["deploy", "certs", "--deploy", str(path)]) == 0
    dep = load_deployment(path)
    sc = load_scenario("paper-navigation")
    hosts = {
        h: HostLauncher(sc, tmp_path / f"out-{h}", deployment=dep, host_name=h) for h in ("control", "a")
    }
    root = f"pinswarm/{dep.run_id}"
    seen: dict[int, int] = {}
    try:
        for h in ("control", "a"):
            hosts[h].start_routers()
        hub, leaf = hosts["control"], hosts["a"]
        tls_ep = dep.hosts["control"].router
        certs = dep.certs / "a"
        ca = dep.certs / "control" / "ca.pem"
        impostor = foreign_identity(tmp_path / "impostor", "127.0.0.1")
        pw = leaf.bundle.password
        assert refused(tls_ep, client_tls(ca), "router-a", pw), "a client without a certificate got in"
        assert refused(tls_ep, client_tls(ca, *impostor), "router-a", pw), "a foreign CA's certificate got in"
        assert refused(tls_ep.replace("tls/", "tcp/"), None, "router-a", pw), "plaintext got in"
        assert refused(tls_ep, client_tls(ca, certs / "router.pem", certs / "router.key")), "no password"
        assert "tls/" not in hub.endpoint() and "127.0.0.1" in hub.endpoint()  # services: loopback only

        # the hub sees host a's router linked, over TLS
        watch = hub.open_watch()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not list(watch.session.info.routers_zid()):
            time.sleep(0.2)
        observer = watch.session.declare_subscriber(f"{root}/**", ticks_seen(seen, (ALLOWED, FORGED)))
        # a session holding host a's router certificate and password gets host a's rights, no more
        rogue = session(tls_ep, client_tls(ca, certs / "router.pem", certs / "router.key"), "router-a", pw)
        time.sleep(1.0)
        rogue.put(f"{root}/agents/1/cmd", encode("cmd", dep.run_id, ALLOWED, {"shard": 1}))
        for key in ("monitor/assign", "world/state", "agents/2/cmd", "control/world", "operator/0/ref"):
            rogue.put(f"{root}/{key}", encode("x", dep.run_id, FORGED, {}))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not seen.get(ALLOWED):
            time.sleep(0.1)
        time.sleep(0.5)
        rogue.close()
        observer.undeclare()
    finally:
        for h in hosts.values():
            if h.watch is not None:
                h.watch.close()
            h.shutdown()
    assert seen.get(ALLOWED) == 1, "host a's router could not write host a's agent keys"
    assert seen.get(FORGED, 0) == 0, "the hub passed a write outside host a's principals"
