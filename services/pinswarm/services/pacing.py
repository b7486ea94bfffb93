"""Run pace: ``fast`` (as fast as possible) or real time x factor, as the launcher and the gateway take it."""

from __future__ import annotations

import math
import re


def parse_pace(text: str) -> float | None:
    """``fast`` -> None (as fast as possible); ``realtime`` -> 1.0; ``realtime:F`` -> F (finite, > 0).

    Raises ValueError naming the accepted forms.
    """
    if text == "fast":
        return None
    if text == "realtime":
        return 1.0
    m = re.fullmatch(r"realtime:([0-9]*\.?[0-9]*)", text)
    try:
        factor = float(m.group(1)) if m else -1.0
    except ValueError:
        factor = -1.0
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"pace: expected fast, realtime or realtime:FACTOR (FACTOR > 0), got {text!r}")
    return factor


BEHIND_AFTER = 1.0  # s behind the pace before a run is flagged behind real time
CAUGHT_UP_WITHIN = 0.25  # s behind (or less) at which it is back on pace


class PaceWatch:
    """Whether a paced run keeps its pace (wall-clock only: never part of the record's events).

    :meth:`observe` is told, at the start of each tick k, how late the tick starts against its due
    time (``lag`` seconds, <= 0 when on time). A run more than ``BEHIND_AFTER`` s late is *behind real
    time* from that tick until it is back within ``CAUGHT_UP_WITHIN`` s; each spell is kept (first tick,
    last tick, the largest lag). :meth:`summary` gives the achieved real-time factor over the paced ticks
    (simulated seconds per wall second) beside the asked one.
    """

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.spells: list[dict] = []
        self.behind = False
        self._first: tuple[int, float] | None = None
        self._last: tuple[int, float] | None = None
        self.factor: float | None = None

    def observe(self, k: int, now: float, lag: float, factor: float) -> str | None:
        """Note tick k starting ``lag`` s late at pace ``factor``; "behind" or "caught_up" on a change."""
        self.factor = factor
        if self._first is None:
            self._first = (k, now)
        self._last = (k, now)
        if not self.behind and lag > BEHIND_AFTER:
            self.behind = True
            self.spells.append({"from_tick": k, "to_tick": k, "max_lag_s": round(lag, 3)})
            return "behind"
        if self.behind:
            spell = self.spells[-1]
            spell["to_tick"] = k
            spell["max_lag_s"] = max(spell["max_lag_s"], round(lag, 3))
            if lag <= CAUGHT_UP_WITHIN:
                self.behind = False
                return "caught_up"
        return None

    def achieved(self) -> float | None:
        """Simulated seconds per wall second over the ticks seen (None before two ticks)."""
        if self._first is None or self._last is None or self._last[1] <= self._first[1]:
            return None
        return (self._last[0] - self._first[0]) * self.dt / (self._last[1] - self._first[1])

    def summary(self) -> dict:
        rtf = self.achieved()
        return {
            "asked_real_time_factor": self.factor,
            "achieved_real_time_factor": None if rtf is None else round(rtf, 4),
            "behind_real_time": bool(self.spells),
            "behind_spells": self.spells,
        }
