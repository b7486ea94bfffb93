"""The shard map of the distributed runtime: which agents each agent process ("shard") holds.

Shard s holds agents [s*K, (s+1)*K) for K agents per process (the last shard may hold fewer). The world,
the agent shards, the launcher and the gateway all read this one map, so a ``cmd`` message's ids can be
checked against it (``pinswarm.protocol.messages.cmd_from``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_LAYOUT_RULE", "default_agents_per_process", "shard_ids", "shard_of"]

DEFAULT_LAYOUT_RULE = "one agent process per core: K = ceil(N / cores)"


def default_agents_per_process(n_agents: int, cores: int | None = None) -> int:
    """The default K (agents per agent process) for N agents on a host of ``cores`` cores (default: this
    host's): one agent process per core, so the agent shards, the world, the monitor and the operators
    fit the host's cores (``up``, ``serve`` missions and the client use it when no K is given)."""
    import os

    cores = max(1, int(cores or os.cpu_count() or 1))
    return max(1, -(-int(n_agents) // cores))


def shard_ids(n_agents: int, per_process: int) -> dict[int, np.ndarray]:
    """Shard s -> its agent ids [s*K, (s+1)*K), K = ``per_process`` (at least 1)."""
    k = max(1, int(per_process))
    return {
        s: np.arange(s * k, min((s + 1) * k, n_agents), dtype=np.int64)
        for s in range((n_agents + k - 1) // k)
    }


def shard_of(n_agents: int, per_process: int) -> np.ndarray:
    """Agent id -> the shard that holds it, (N,) int64."""
    return np.arange(n_agents, dtype=np.int64) // max(1, int(per_process))
