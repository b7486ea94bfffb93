"""Process entry points of the distributed runtime: router, world, agent shards, monitor, operators."""
