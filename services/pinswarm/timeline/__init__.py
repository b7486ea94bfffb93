"""Rerun timelines of a run: entity paths, record -> columns conversion, logging, sinks.

``log_run`` / ``TickLogger`` (:mod:`pinswarm.timeline.logger`) need ``rerun-sdk``; the entity table and
the conversion (``entities``, ``convert``) are pure Python / numpy. See ``docs/rerun.md``.
"""

from pinswarm.timeline.entities import ENTITIES, RRD_NAME, SIM_TIME, TICK

__all__ = ["ENTITIES", "RRD_NAME", "SIM_TIME", "TICK"]
