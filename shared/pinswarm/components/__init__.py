"""The four components of docs/model.md §1, each a deterministic ``step`` over tick-stamped messages."""

from pinswarm.components.controller import AgentController, ControlTerms, compute_terms
from pinswarm.components.messages import (
    Assignment,
    Command,
    Event,
    GroupInfo,
    Reference,
    SenseFrame,
    TableBatch,
    WorldState,
    merge_commands,
)
from pinswarm.components.monitor import MonitorOutput, NetworkMonitor
from pinswarm.components.operator import Operator, OperatorConfig
from pinswarm.components.world import World, sense

__all__ = [
    "AgentController",
    "Assignment",
    "Command",
    "ControlTerms",
    "Event",
    "GroupInfo",
    "MonitorOutput",
    "NetworkMonitor",
    "Operator",
    "OperatorConfig",
    "Reference",
    "SenseFrame",
    "TableBatch",
    "World",
    "WorldState",
    "compute_terms",
    "merge_commands",
    "sense",
]
