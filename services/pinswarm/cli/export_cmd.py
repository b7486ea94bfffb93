"""``pinswarm export RUN_DIR --mcap OUT.mcap``: a run record as MCAP with ROS 2 message types.

Also the ``--mcap PATH`` option of ``simulate`` and ``up`` (:func:`add_mcap_argument`), checked before the
run (:func:`check_mcap_path`: bad input exits 2 naming ``--mcap``) and written after it
(:func:`write_mcap_for_run`). ``mcap`` and ``mcap-ros2-support`` are imported only when a file is written.
Topics and types: docs/foxglove.md.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from pinswarm.cli.errors import UsageError


def register(sub) -> None:
    p = sub.add_parser(
        "export",
        help="write a run record as MCAP with ROS 2 message types (Foxglove, ros2 bag)",
        description="Write RUN_DIR's record (run.npz + run.json, or the chunks of an unfinished run) as an "
        "MCAP file of standard ROS 2 messages stamped with sim time: agents as geometry_msgs/PoseArray, "
        "map, edges, plans, waypoints, goals and groups as visualization_msgs/MarkerArray, metrics on "
        "std_msgs, events as rcl_interfaces/Log on /rosout (docs/foxglove.md). Needs no ROS 2 install.",
    )
    p.add_argument("run", metavar="RUN_DIR", help="a run folder (run.npz + run.json)")
    p.add_argument("--mcap", required=True, metavar="OUT.mcap", help="the MCAP file to write")
    p.add_argument("--force", action="store_true", help="replace OUT.mcap if it exists")
    p.set_defaults(handler=run)


def add_mcap_argument(p) -> None:
    """``--mcap PATH`` for a command that writes a run record (``simulate``, ``up``)."""
    p.add_argument(
        "--mcap",
        default=None,
        metavar="PATH",
        help="also write the run as MCAP with ROS 2 message types (as `pinswarm export`; --force replaces an "
        "existing file)",
    )


def check_mcap_path(path: str | None, force: bool, option: str = "--mcap") -> Path | None:
    """UsageError (exit 2, naming ``option``) unless ``path`` can be written; None when not given."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option} {p}: is a folder, not a file")
    if p.exists() and not force:
        raise UsageError(f"{option} {p}: exists already; pass --force to replace it")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{option} {p}: the folder {parent} does not exist")
    probe = parent / f".{p.name}.probe{os.getpid()}"
    try:  # os.access says yes to root on a read-only mount: try for real
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"{option} {p}: cannot write to {parent} ({exc.strerror})") from None
    return p


def write_mcap_for_run(run_dir: str | os.PathLike, path: Path | None) -> Path | None:
    """After a run: write its MCAP export to ``path`` (checked before the run). None when not asked."""
    if path is None:
        return None
    from pinswarm.ros2.mcap_file import export_run

    out, count = export_run(run_dir, path)
    print(f"  wrote {out} ({count} ROS 2 messages; open it in Foxglove, or see docs/foxglove.md)", flush=True)
    return out


def run(args) -> int:
    from pinswarm.record import RecordError
    from pinswarm.record.chunks import has_chunks

    src = Path(args.run)
    if not src.is_dir():
        raise UsageError(f"RUN_DIR: {src} is not a run folder")
    missing = [f for f in ("run.npz", "run.json") if not (src / f).exists()]
    if missing and not has_chunks(src):
        raise UsageError(f"RUN_DIR: {src} has no {' or '.join(missing)}")
    out = check_mcap_path(args.mcap, args.force)
    from pinswarm.ros2.mcap_file import export_run

    try:
        path, count = export_run(src, out)
    except (RecordError, ValueError, KeyError) as exc:
        raise UsageError(f"RUN_DIR: cannot read the record in {src}: {exc}") from exc
    except OSError as exc:
        print(f"pinswarm export: error: --mcap {out}: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {path}: {count} ROS 2 messages")
    return 0
