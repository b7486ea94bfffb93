"""``--out`` and ``--force`` of the commands that write a run record (``simulate``, ``up``).

The folder is claimed before the run starts (``pinswarm.record.outdir``): a file, an unwritable
folder, a folder already holding a record (without ``--force``) or one another run is writing to is bad
input (exit 2, the message names ``--out``). So is an empty ``--out ""``: it names no folder, and is not
taken to mean the default one (:func:`out_or_default`).
"""

from __future__ import annotations

from pinswarm.cli.errors import UsageError
from pinswarm.record.outdir import OutClaim, OutFolderError, claim_out


def add_out_arguments(p, default: str) -> None:
    p.add_argument("--out", default=None, help=f"output folder (default: {default})")
    p.add_argument(
        "--force", action="store_true", help="replace the record an existing --out folder already holds"
    )


def claim(out: str, force: bool) -> OutClaim:
    try:
        return claim_out(out, force=force, option="--out")
    except OutFolderError as exc:
        raise UsageError(str(exc)) from None


def out_or_default(out: str | None, default: str, option: str = "--out") -> str:
    """``out`` as given, or ``default`` when the flag was not given; an empty or blank value is bad input
    (it used to mean the default folder silently)."""
    if out is None:
        return default
    if not out.strip():
        raise UsageError(f"{option}: empty; give a folder, or omit {option} for {default}")
    return out
