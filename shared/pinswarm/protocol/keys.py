"""Key-expression layout, namespaced by run: ``pinswarm/<run>/...`` (protocol v2).

=================================  ===========================================================
key                                what
=================================  ===========================================================
``pinswarm/<run>/world/state``     WorldState of tick k (world -> monitor, operators, observers)
``pinswarm/<run>/world/tick``      all inputs of tick k for the agent shards (world -> shards)
``pinswarm/<run>/world/row``       the recorded row k and its events (world -> recorder)
``pinswarm/<run>/agents/<s>/cmd``  Command of shard s for tick k, with its tables (shard -> world)
``pinswarm/<run>/monitor/assign``  Assignment in force from tick k (monitor -> world, operators)
``pinswarm/<run>/operator/<o>/ref``  Reference of operator o for tick k (operator -> world)
``pinswarm/<run>/control/<target>``  control commands (launcher, gateway -> a service)
``pinswarm/<run>/status/<service>``  readiness, completion, errors (service -> launcher)
``pinswarm/<run>/alive/<service>``   liveliness tokens (one per process)
=================================  ===========================================================

A ``*`` in place of ``<s>``, ``<o>`` or ``<service>`` (``Keys.ANY``) is a zenoh wildcard of one chunk:
``Keys.cmd(Keys.ANY)`` subscribes to every shard's commands. :meth:`Keys.parse` maps a concrete key of
the run back to its topic and argument, so no caller splits key strings by hand.
"""

from __future__ import annotations

import re
from typing import NamedTuple

# A run id is also a command-line value of every service: it cannot start with "-" (or "." / "_").
RUN_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
_RUN_RE = re.compile(RUN_ID_PATTERN)


def check_run_id(run: str) -> str:
    if not _RUN_RE.match(run):
        raise ValueError(
            f"run id {run!r}: use 1-64 characters of [A-Za-z0-9_.-], starting with a letter or digit"
        )
    return run


class Key(NamedTuple):
    """A parsed key of one run: its ``topic`` (the name of the :class:`Keys` member that builds it:
    ``state``, ``tick``, ``row``, ``assign``, ``cmd``, ``ref``, ``control``, ``status``, ``alive``)
    and its argument (shard, operator, target or service; None for the fixed keys)."""

    topic: str
    arg: str | None = None


# (first chunk, last chunk) of a three-chunk key -> topic; the middle chunk is the argument
_WITH_ARG = {("agents", "cmd"): "cmd", ("operator", "ref"): "ref"}
# first chunk of a two-chunk key with an argument -> topic
_TAIL_ARG = {"control": "control", "status": "status", "alive": "alive"}
_FIXED = {"world/state": "state", "world/tick": "tick", "world/row": "row", "monitor/assign": "assign"}


class Keys:
    ANY = "*"  # one-chunk wildcard, in place of a shard, operator, target or service

    def __init__(self, run: str):
        self.run = check_run_id(run)
        self.root = f"pinswarm/{run}"

    def parse(self, key: str) -> Key | None:
        """The topic and argument of ``key``, or None if it is not a key of this run's layout."""
        prefix = self.root + "/"
        if not key.startswith(prefix):
            return None
        suffix = key[len(prefix) :]
        if suffix in _FIXED:
            return Key(_FIXED[suffix])
        parts = suffix.split("/")
        if len(parts) == 3 and (parts[0], parts[2]) in _WITH_ARG and parts[1]:
            return Key(_WITH_ARG[parts[0], parts[2]], parts[1])
        if len(parts) == 2 and parts[0] in _TAIL_ARG and parts[1]:
            return Key(_TAIL_ARG[parts[0]], parts[1])
        return None

    @property
    def state(self) -> str:
        return f"{self.root}/world/state"

    @property
    def row(self) -> str:
        return f"{self.root}/world/row"

    def cmd(self, shard: int | str) -> str:
        return f"{self.root}/agents/{shard}/cmd"

    @property
    def tick(self) -> str:
        return f"{self.root}/world/tick"

    @property
    def assign(self) -> str:
        return f"{self.root}/monitor/assign"

    def ref(self, op: int | str) -> str:
        return f"{self.root}/operator/{op}/ref"

    def control(self, target: str) -> str:
        return f"{self.root}/control/{target}"

    def status(self, service: str) -> str:
        return f"{self.root}/status/{service}"

    def alive(self, service: str) -> str:
        return f"{self.root}/alive/{service}"

    @property
    def everything(self) -> str:
        return f"{self.root}/**"
