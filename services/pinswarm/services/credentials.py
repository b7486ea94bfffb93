"""Zenoh credentials and access control of a run: who may connect to its router and publish on which keys.

Every router a launcher (``pinswarm up``) or the gateway (``pinswarm serve``) starts accepts only sessions
that authenticate with zenoh's user/password extension (``transport.auth.usrpwd``), and its access
control list (``access_control``, default deny) lets each principal publish only its own keys of
protocol v2 (``pinswarm.protocol.keys``):

=============  ================================================================================
principal      may put / declare liveliness tokens on (``pinswarm/<run>/...``)
=============  ================================================================================
world          ``world/state``, ``world/tick``, ``world/row``, ``status/world``, ``alive/world``
monitor        ``monitor/assign`` (only the monitor publishes assignments), ``alive/monitor``
operator-<o>   ``operator/<o>/ref``, ``alive/operator-<o>``
agent-<s>      ``agents/<s>/cmd`` (its own shard's commands only), ``alive/agent-<s>``
recorder       ``alive/recorder``
gateway        ``control/**`` (only the gateway sends control), ``mission`` (``serve --deploy``)
launcher       nothing (``pinswarm up --deploy`` watches the liveliness tokens)
router         everything (a linked router of ``--topology two-hosts``, on loopback)
router-<h>     what host ``<h>``'s principals may write (a deployment's router links, known by their
               TLS certificate's common name: :func:`peer_router`)
=============  ================================================================================

Every principal may subscribe to (and receive) any ``pinswarm/**`` key; nothing on the bus is secret,
what matters is who may write. Passwords are drawn from ``secrets`` per run (per gateway for the
gateway's router, whose ACL names the run segment ``*``), and reach each process as an *identity file*:
a 0600 JSON file in a 0700 folder, whose path (never its content) is on the command line; the folder is
removed when the run (or the gateway) ends, and by the next run or gateway when its owner was killed
before it could (:mod:`pinswarm.services.identity_folder`). Between hosts (``pinswarm up --deploy``),
the same identity files carry a router's TLS material (``transport.link.tls``,
:mod:`pinswarm.services.certs`) and the ACL grants each linked router, known by its certificate's
common name, the keys of the principals behind it (:func:`peer_router`). docs/threat-model.md says what
this protects.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import stat
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from pinswarm.services.identity_folder import make_folder

ROUTER = "router"
READ_MESSAGES = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"]
ALL_MESSAGES = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
]
WRITE_MESSAGES = ["put", "delete", "liveliness_token"]


class IdentityError(ValueError):
    """An identity file that is missing, malformed or readable by others."""


def writable_keys(principal: str, run: str = "*") -> list[str]:
    """The key expressions ``principal`` may write (put, delete, liveliness token) for run ``run``."""
    root = f"pinswarm/{run}"
    if principal == ROUTER:
        return ["**"]
    if principal == "gateway":  # control, and the announcement of a mission to the hosts of a deployment
        return [f"{root}/control/**", f"{root}/mission"]
    if principal == "world":
        own = ["world/state", "world/tick", "world/row", "status/world"]
    elif principal == "monitor":
        own = ["monitor/assign"]
    elif principal == "recorder":
        own = []
    elif principal == "launcher":
        return []
    elif principal.startswith("operator-") and principal[9:].isdigit():
        own = [f"operator/{int(principal[9:])}/ref"]
    elif principal.startswith("agent-") and principal[6:].isdigit():
        own = [f"agents/{int(principal[6:])}/cmd"]
    else:
        raise ValueError(f"unknown principal {principal!r}")
    return [f"{root}/{k}" for k in own] + [f"{root}/alive/{principal}"]


def peer_router(name: str, principals: list[str], run: str, **subject) -> dict:
    """A linked router of a deployment, for :func:`access_control`: its subject (``cert_common_names``,
    ``usernames`` or ``zids``, as zenoh's ACL subjects) and the keys it may write, those of ``principals``
    (the principals whose traffic it forwards: its own host's, or for the world host's router, those of
    every other host)."""
    keys = sorted({k for p in principals for k in writable_keys(p, run)})
    return {"id": name, "keys": keys, **subject}


def access_control(
    principals: list[str], run: str = "*", router_ids: list[str] = (), peers: list[dict] = ()
) -> dict:
    """zenoh's ``access_control`` section: default deny, reads for all, writes per principal.

    ``peers``: linked routers of a deployment (:func:`peer_router`), each allowed to write (and to reply
    to liveliness queries on) only the keys of the principals behind it.

    ``router_ids``: the ZIDs of the routers this one dials. A router that *opened* the link to another
    did not authenticate it (user/password authenticates the opener only), so on that side the link is
    known by the other router's ZID alone: as trustworthy as the endpoint it dialled (on loopback, this
    host's). Between hosts, ``peers`` known by their TLS certificate names take that place."""
    rules = [
        {
            "id": "read",
            "messages": READ_MESSAGES,
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": ["pinswarm/**"],
        },
        {
            "id": "deliver",
            "messages": ALL_MESSAGES,
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": ["**"],
        },
    ]
    subjects, policies = [], []

    def grant(name: str, subject: dict, messages: list[str], keys: list[str]) -> None:
        own = []
        if keys:  # a principal that writes nothing (the launcher's watch) reads only
            rules.append(
                {
                    "id": f"write-{name}",
                    "messages": messages,
                    "flows": ["ingress"],
                    "permission": "allow",
                    "key_exprs": keys,
                }
            )
            own = [f"write-{name}"]
        subjects.append({"id": name, **subject})
        policies.append({"rules": ["read", "deliver", *own], "subjects": [name]})

    for p in principals:
        messages = ALL_MESSAGES if p == ROUTER else WRITE_MESSAGES
        grant(p, {"usernames": [p]}, messages, writable_keys(p, run))
    for peer in peers:
        subject = {k: v for k, v in peer.items() if k not in ("id", "keys")}
        grant(peer["id"], subject, [*WRITE_MESSAGES, "reply"], peer["keys"])
    if router_ids and ROUTER in principals:
        subjects.append({"id": "linked-routers", "zids": list(router_ids)})
        policies.append({"rules": ["read", "deliver", f"write-{ROUTER}"], "subjects": ["linked-routers"]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def run_principals(n_operators: int, n_shards: int, *, recorder: bool = True, gateway: bool = False) -> list:
    """Every principal of one run (plus the gateway's, and the linked routers')."""
    names = ["world", "monitor", *[f"operator-{o}" for o in range(n_operators)]]
    names += [f"agent-{s}" for s in range(n_shards)]
    names += ["recorder"] * recorder + ["gateway"] * gateway + [ROUTER]
    return names


def write_private(path: Path, text: str) -> Path:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(path, 0o600)
    return path


@dataclass
class ZenohCredentials:
    """The passwords of one router's principals, and their identity files in a private folder."""

    principals: list[str]
    run: str = "*"
    folder: Path = field(default=None)
    passwords: dict[str, str] = field(default_factory=dict)
    router_ids: list[str] = field(default_factory=list)

    def __post_init__(self):
        if self.folder is None:  # mode 0700, with an owner file; stale folders of ended owners swept
            self.folder = make_folder()
        self.folder = Path(self.folder)
        for p in self.principals:
            self.passwords.setdefault(p, secrets.token_urlsafe(24))
        self._written: dict[str, Path] = {}

    def identity(self, principal: str) -> Path:
        """The identity file of a client process (``user``, ``password``), written once, mode 0600."""
        if principal not in self.passwords:
            raise ValueError(
                f"{principal!r} is not a principal of this router (known: {len(self.passwords)})"
            )
        path = self._written.get(principal)
        if path is None:
            body = {"user": principal, "password": self.passwords[principal]}
            path = write_private(self.folder / f"{principal}.json", json.dumps(body))
            self._written[principal] = path
        return path

    def router_id(self, index: int) -> str:
        """The ZID of router ``index`` of this run (32 hex digits, drawn once)."""
        while len(self.router_ids) <= index:
            self.router_ids.append(f"{secrets.randbits(127) | (1 << 126):x}")
        return self.router_ids[index]

    def router_identity(self, index: int = 0, dials: tuple[int, ...] = ()) -> Path:
        """Router ``index``'s identity file: its ZID, the user/password dictionary, the ACL, and the
        credentials it presents to the routers it dials (``dials``, indices; only those are trusted by ZID:
        a client claiming a ZID cannot get a router's rights from a router it does not dial)."""
        key = f"@router-{index}-{tuple(dials)}"
        if key not in self._written:
            acl = access_control(self.principals, self.run, [self.router_id(i) for i in dials])
            body = {"id": self.router_id(index), "user": ROUTER, "password": self.passwords[ROUTER]}
            self._written[key] = self._router_file(f"router-{index}", body, acl)
        return self._written[key]

    def host_router_identity(
        self, user: str, password: str, peers: list[dict], tls: dict | None = None, zid: str | None = None
    ) -> Path:
        """The identity file of a deployment host's router (``pinswarm up --deploy``): the credentials it
        dials the world host's router with (``user``, ``password``), its ZID, the dictionary of this
        host's principals and of the routers that dial it (in :attr:`passwords`), an ACL granting the
        linked routers ``peers`` (:func:`peer_router`), and its TLS material (``transport.link.tls``)."""
        body = {"user": user, "password": password, **({"id": zid} if zid else {})}
        if tls is not None:
            body["tls"] = tls
        acl = access_control(self.principals, self.run, peers=peers)
        return self._router_file("router-host", body, acl)

    def _router_file(self, stem: str, body: dict, acl: dict) -> Path:
        dictionary = self.folder / "users.txt"
        if not dictionary.exists():
            write_private(dictionary, "".join(f"{u}:{pw}\n" for u, pw in self.passwords.items()))
        body = {**body, "dictionary_file": str(dictionary), "access_control": acl}
        return write_private(self.folder / f"{stem}.json", json.dumps(body))

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def load_identity(path: str | os.PathLike) -> dict:
    """Read an identity file; refused if group or others may read it (as ssh refuses a key)."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
        doc = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise IdentityError(f"zenoh identity {p}: {exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise IdentityError(
            f"zenoh identity {p}: readable by others (mode {stat.S_IMODE(mode):o}); chmod 600"
        )
    if (
        not isinstance(doc, dict)
        or not isinstance(doc.get("user"), str)
        or not isinstance(doc.get("password"), str)
    ):
        raise IdentityError(f"zenoh identity {p}: expected a JSON map with user and password")
    return doc


def apply_identity(cfg: zenoh.Config, path: str | os.PathLike) -> zenoh.Config:
    """Insert an identity file's credentials (and, for a router, its dictionary and ACL) into ``cfg``."""
    doc = load_identity(path)
    usrpwd = {"user": doc["user"], "password": doc["password"]}
    if "dictionary_file" in doc:
        usrpwd["dictionary_file"] = str(doc["dictionary_file"])
    cfg.insert_json5("transport/auth/usrpwd", json.dumps(usrpwd))
    if "id" in doc:
        cfg.insert_json5("id", json.dumps(str(doc["id"])))
    if "access_control" in doc:
        cfg.insert_json5("access_control", json.dumps(doc["access_control"]))
    if "tls" in doc:
        cfg.insert_json5("transport/link/tls", json.dumps(doc["tls"]))
    return cfg
