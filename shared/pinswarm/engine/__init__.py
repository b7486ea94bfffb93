"""In-process wiring of the components (the reference implementation and the batch engine).

The tick itself is :mod:`pinswarm.engine.kernel`'s; each wiring supplies a transport
(:mod:`pinswarm.engine.transport`). The names below load their module on first use (PEP 562): a service
process that needs one builder (``build_controller``) does not load the in-process engine, its summary
and its record writer.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinswarm.lazy import lazy_getattr

# name -> module that defines it
_HOME = {
    "build_controller": "pinswarm.engine.build",
    "build_monitor": "pinswarm.engine.build",
    "build_operators": "pinswarm.engine.build",
    "build_world": "pinswarm.engine.build",
    "operator_config": "pinswarm.engine.build",
    "Engine": "pinswarm.engine.inprocess",
    "RunResult": "pinswarm.engine.inprocess",
    "build_components": "pinswarm.engine.inprocess",
    "make_result": "pinswarm.engine.inprocess",
    "TickKernel": "pinswarm.engine.kernel",
    "serve_references": "pinswarm.engine.roles",
    "DelayLine": "pinswarm.engine.transport",
    "Transport": "pinswarm.engine.transport",
    "Recorder": "pinswarm.record",
}

__all__ = [
    "DelayLine",
    "Engine",
    "Recorder",
    "RunResult",
    "TickKernel",
    "Transport",
    "build_components",
    "build_controller",
    "build_monitor",
    "build_operators",
    "build_world",
    "make_result",
    "operator_config",
    "serve_references",
]

if TYPE_CHECKING:
    from pinswarm.engine.build import (
        build_controller,
        build_monitor,
        build_operators,
        build_world,
        operator_config,
    )
    from pinswarm.engine.inprocess import Engine, RunResult, build_components, make_result
    from pinswarm.engine.kernel import TickKernel
    from pinswarm.engine.roles import serve_references
    from pinswarm.engine.transport import DelayLine, Transport
    from pinswarm.record import Recorder


__getattr__ = lazy_getattr(__name__, _HOME, globals())
