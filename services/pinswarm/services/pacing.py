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
