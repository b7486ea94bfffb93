"""In-process wiring of the components (the reference implementation and the batch engine).

The tick itself is :mod:`pinswarm.engine.kernel`'s; each wiring supplies a transport
(:mod:`pinswarm.engine.transport`).
"""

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
