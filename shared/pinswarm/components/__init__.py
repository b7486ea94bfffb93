"""The four components of docs/model.md §1, each a deterministic ``step`` over tick-stamped messages.

The names below load their module on first use (PEP 562), so that a process importing one component
(an agent service: the controller and the messages) does not load the others (the monitor's network and
planning layers, the operators' planners).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinswarm.lazy import lazy_getattr

# name -> submodule of pinswarm.components that defines it
_HOME = {
    "AgentController": "controller",
    "ControlTerms": "controller",
    "compute_terms": "controller",
    "Assignment": "messages",
    "Command": "messages",
    "Event": "messages",
    "GroupInfo": "messages",
    "Reference": "messages",
    "SenseFrame": "messages",
    "TableBatch": "messages",
    "WorldState": "messages",
    "merge_commands": "messages",
    "MonitorOutput": "monitor",
    "NetworkMonitor": "monitor",
    "Operator": "operator",
    "OperatorConfig": "operator",
    "World": "world",
    "sense": "world",
}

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

if TYPE_CHECKING:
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


__getattr__ = lazy_getattr(__name__, {name: f".{module}" for name, module in _HOME.items()}, globals())
