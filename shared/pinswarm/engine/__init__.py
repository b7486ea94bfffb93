"""In-process wiring of the components (the reference implementation and the batch engine)."""

from pinswarm.engine.inprocess import DelayLine, Engine, RunResult, build_components, operator_config

__all__ = ["DelayLine", "Engine", "RunResult", "build_components", "operator_config"]
