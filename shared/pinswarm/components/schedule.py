"""External inputs to the monitor (goals, merge requests), each in force from the tick it was promised.

A gateway (or a test) promises an input for tick ``at``; the monitor applies it with its decision on
tick ``at - 1`` (so it is in force from ``at``), or with the next decision when ``at`` has passed.
Every wiring (the in-process engine, the monitor service) keeps its inputs in one
:class:`MonitorInputs`, so a live run replays offline to the same trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["MonitorInputs"]


@dataclass
class MonitorInputs:
    pending: list[tuple[int, int, str, tuple]] = field(default_factory=list)  # (at, order, kind, args)
    _order: int = 0

    def goal(self, at: int, group: int | None, goal: tuple[float, float]) -> None:
        """A goal for ``group`` (None: every group) in force from tick ``at``."""
        self._add(at, "goal", (group, (float(goal[0]), float(goal[1]))))

    def merge(self, at: int, a: int, b: int) -> None:
        """A request to merge groups ``a`` and ``b``, decided with the monitor's decision on ``at - 1``."""
        self._add(at, "merge", (int(a), int(b)))

    def _add(self, at: int, kind: str, args: tuple) -> None:
        self.pending.append((int(at), self._order, kind, args))
        self._order += 1

    def apply_due(self, monitor, k: int) -> None:
        """Hand ``monitor`` every input due by tick k + 1, in the order they were given."""
        due = sorted(p for p in self.pending if p[0] <= k + 1)
        self.pending = [p for p in self.pending if p[0] > k + 1]
        for _, _, kind, args in sorted(due, key=lambda p: p[1]):
            if kind == "goal":
                monitor.set_goal(*args)
            else:
                monitor.request_merge(*args)
