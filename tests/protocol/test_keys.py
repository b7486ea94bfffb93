"""Key layout of protocol v2: every key a ``Keys`` member builds parses back to its topic and argument;
wildcards are one chunk; foreign and malformed keys parse to None. The one shard map."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pinswarm.protocol import Key, Keys
from pinswarm.protocol.shards import shard_ids, shard_of

K = Keys("run-1")
ARGS = st.from_regex(r"[A-Za-z0-9_.-]{1,12}", fullmatch=True)


@given(ARGS)
def test_every_built_key_parses_back(arg):
    for topic in ("cmd", "ref", "control", "status", "alive"):
        assert K.parse(getattr(K, topic)(arg)) == Key(topic, arg)
    for topic in ("state", "tick", "row", "assign"):
        assert K.parse(getattr(K, topic)) == Key(topic)


def test_wildcards_are_one_chunk():
    assert K.cmd(K.ANY) == "pinswarm/run-1/agents/*/cmd"
    assert K.ref(K.ANY) == "pinswarm/run-1/operator/*/ref"
    assert K.alive(K.ANY) == "pinswarm/run-1/alive/*"
    assert K.everything == "pinswarm/run-1/**"


@pytest.mark.parametrize(
    "key",
    [
        "pinswarm/run-2/world/state",  # another run
        "pinswarm/run-1x/world/state",  # a run whose id starts with ours
        "pinswarm/run-1/world/other",
        "pinswarm/run-1/agents/3",
        "pinswarm/run-1/agents//cmd",
        "pinswarm/run-1/operator/1/ref/extra",
        "pinswarm/run-1/alive/",
        "pinswarm/run-1",
        "",
    ],
)
def test_foreign_and_malformed_keys_parse_to_none(key):
    assert K.parse(key) is None


@given(st.integers(0, 300), st.integers(-2, 40))
def test_shard_map_partitions_the_agents(n, per_process):
    shards = shard_ids(n, per_process)
    ids = np.concatenate([shards[s] for s in sorted(shards)]) if shards else np.zeros(0, np.int64)
    np.testing.assert_array_equal(ids, np.arange(n))
    owner = shard_of(n, per_process)
    for s, members in shards.items():
        assert (owner[members] == s).all()
        assert 1 <= len(members) <= max(1, per_process)
