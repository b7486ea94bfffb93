"""How the CLI prints numbers and tables: units always, sensible precision, ``n/a`` for a missing value."""

from __future__ import annotations


def quantity(value, unit: str = "", digits: int = 2) -> str:
    """``0.648 m``, ``24.68 s``, ``n/a`` (None or not finite)."""
    if value is None:
        return "n/a"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if v != v or v in (float("inf"), float("-inf")):
        return "n/a"
    text = f"{v:.{digits}f}"
    return f"{text} {unit}" if unit else text


def metres(value, digits: int = 3) -> str:
    return quantity(value, "m", digits)


def seconds(value, digits: int = 2) -> str:
    return quantity(value, "s", digits)


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 run``, ``3 runs``."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"


def table(headers: list[str], rows: list[list]) -> str:
    """A plain-text table: a header line, then one left-aligned line per row (columns two spaces apart)."""
    cells = [[str(h) for h in headers]] + [["" if c is None else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in cells]
    return "\n".join(lines)
