"""Bearer tokens of the mission-control API.

Two roles:

* **admin** — manages missions (create, stop, pause / resume / step / pace, a goal for the whole swarm)
  and may command any group (goals, claims; it can also release anyone's claim).
* **operator** ``<name>`` — may claim a free group, and then commands only the groups it holds (goal,
  reference, waypoints, release).

Reads (GET) need no token: the gateway binds to 127.0.0.1 by default. Every write needs
``Authorization: Bearer <token>``: none or an unknown token is 401, a known token acting outside its
rights is 403.

Where tokens come from (later sources add to or override earlier ones):

1. ``--tokens FILE``: JSON or TOML, ``{"admin": "<token>", "operators": {"alice": "<token>", ...}}``.
2. The environment: ``PINSWARM_ADMIN_TOKEN`` (the admin token) and ``PINSWARM_OPERATOR_TOKENS``
   (``alice=<token>,bob=<token>``).
3. If no admin token is configured at all, one is generated at start (and printed by ``pinswarm serve``,
   as Jupyter does).

Tokens are compared in constant time; they must be 8-256 printable characters without spaces.
"""

from __future__ import annotations

import hmac
import json
import os
import re
import secrets
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

ADMIN = "admin"
ENV_ADMIN = "PINSWARM_ADMIN_TOKEN"
ENV_OPERATORS = "PINSWARM_OPERATOR_TOKENS"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_TOKEN_RE = re.compile(r"^[\x21-\x7e]{8,256}$")


class TokenError(ValueError):
    """A token configuration that cannot be used; the text names the source and the entry."""


@dataclass(frozen=True)
class Identity:
    name: str
    role: str  # "admin" | "operator"

    @property
    def is_admin(self) -> bool:
        return self.role == ADMIN


@dataclass
class TokenStore:
    admin: str
    operators: dict[str, str] = field(default_factory=dict)
    generated: bool = False

    def identify(self, token: str | None) -> Identity | None:
        """The identity holding ``token``, or None. Every known token is compared (constant time)."""
        if not token:
            return None
        found = None
        given = token.encode()
        if hmac.compare_digest(given, self.admin.encode()):
            found = Identity(ADMIN, ADMIN)
        for name, tok in self.operators.items():
            if hmac.compare_digest(given, tok.encode()) and found is None:
                found = Identity(name, "operator")
        return found

    @classmethod
    def from_sources(cls, path: str | os.PathLike | None = None, env: Mapping[str, str] | None = None):
        env = os.environ if env is None else env
        admin: str | None = None
        operators: dict[str, str] = {}
        if path is not None:
            admin, operators = _read_file(Path(path))
        if env.get(ENV_ADMIN):
            admin = _check_token(env[ENV_ADMIN], ENV_ADMIN)
        if env.get(ENV_OPERATORS):
            for item in env[ENV_OPERATORS].split(","):
                item = item.strip()
                if not item:
                    continue
                name, sep, tok = item.partition("=")
                if not sep:
                    raise TokenError(f"{ENV_OPERATORS}: expected name=token, got {item!r}")
                operators[_check_name(name.strip(), ENV_OPERATORS)] = _check_token(tok.strip(), ENV_OPERATORS)
        generated = admin is None
        if admin is None:
            admin = secrets.token_urlsafe(24)
        store = cls(admin=admin, operators=operators, generated=generated)
        seen = [admin, *operators.values()]
        if len(set(seen)) != len(seen):
            raise TokenError("tokens: two identities share one token")
        return store


def _check_name(name: str, where: str) -> str:
    if not _NAME_RE.match(name) or name == ADMIN:
        raise TokenError(f"{where}: operator name {name!r}: use 1-64 of [A-Za-z0-9_.-], not 'admin'")
    return name


def _check_token(tok, where: str) -> str:
    if not isinstance(tok, str) or not _TOKEN_RE.match(tok):
        raise TokenError(f"{where}: a token must be 8-256 printable characters without spaces")
    return tok


def _read_file(path: Path) -> tuple[str | None, dict[str, str]]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TokenError(f"--tokens {path}: cannot read ({exc.strerror})") from None
    try:
        doc = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        kind = "TOML" if path.suffix == ".toml" else "JSON"
        raise TokenError(f"--tokens {path}: not valid {kind}: {exc}") from None
    if not isinstance(doc, dict):
        raise TokenError(f"--tokens {path}: expected a table with 'admin' and 'operators'")
    unknown = set(doc) - {"admin", "operators"}
    if unknown:
        raise TokenError(f"--tokens {path}: unknown key {sorted(unknown)[0]!r} (allowed: admin, operators)")
    admin = _check_token(doc["admin"], f"{path}: admin") if "admin" in doc else None
    ops = doc.get("operators", {})
    if not isinstance(ops, dict):
        raise TokenError(f"--tokens {path}: operators must be a table of name = token")
    operators = {
        _check_name(str(n), f"{path}: operators"): _check_token(t, f"{path}: operators.{n}")
        for n, t in ops.items()
    }
    return admin, operators
