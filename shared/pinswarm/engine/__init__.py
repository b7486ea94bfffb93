"""In-process wiring of the components (the reference implementation and the batch engine)."""

from pinswarm.engine.inprocess import (
    DelayLine,
    Engine,
    Recorder,
    RunResult,
    build_components,
    build_controller,
    build_monitor,
    build_operators,
    make_result,
    operator_config,
    serve_references,
)

__all__ = [
    "DelayLine",
    "Engine",
    "Recorder",
    "RunResult",
    "build_components",
    "build_controller",
    "build_monitor",
    "build_operators",
    "make_result",
    "operator_config",
    "serve_references",
]
