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
"""

from __future__ import annotations

import re

# A run id is also a command-line value of every service: it cannot start with "-" (or "." / "_").
RUN_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
_RUN_RE = re.compile(RUN_ID_PATTERN)


def check_run_id(run: str) -> str:
    if not _RUN_RE.match(run):
        raise ValueError(
            f"run id {run!r}: use 1-64 characters of [A-Za-z0-9_.-], starting with a letter or digit"
        )
    return run


class Keys:
    def __init__(self, run: str):
        self.run = check_run_id(run)
        self.root = f"pinswarm/{run}"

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
