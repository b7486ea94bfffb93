"""``pinswarm view RUN_DIR``: open a run's rerun recording, converting run.npz to run.rrd when needed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pinswarm.cli.errors import UsageError

DEFAULT_PORT = 9876


def _port(text: str) -> int:
    from pinswarm.timeline.sinks import port_number

    return port_number(text)


def register(sub) -> None:
    p = sub.add_parser(
        "view",
        help="open a run's rerun recording (converts run.npz to run.rrd when needed)",
        description="Open RUN_DIR/run.rrd in rerun, first writing it from RUN_DIR/run.npz and run.json when "
        "it is missing or older. With a display a native viewer opens; without one (or with --serve) the "
        "recording is served on 127.0.0.1 and the web-viewer URL is printed. RUN_DIR may also be a "
        ".rrd file.",
    )
    p.add_argument("run", metavar="RUN_DIR", help="a run folder (run.npz + run.json) or a .rrd file")
    p.add_argument("--convert", action="store_true", help="only write the .rrd and exit (no viewer)")
    p.add_argument("--force", action="store_true", help="rewrite the .rrd even when it is up to date")
    p.add_argument("--out", default=None, help="where to write the .rrd (default: RUN_DIR/run.rrd)")
    p.add_argument(
        "--arrows", action="store_true", help="add velocity and control arrows (rewrites the .rrd)"
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--spawn", action="store_true", help="open a native viewer (the default when a display exists)"
    )
    mode.add_argument(
        "--serve",
        type=_port,
        nargs="?",
        const=DEFAULT_PORT,
        default=None,
        metavar="PORT",
        help=f"serve on 127.0.0.1: gRPC on PORT, the web viewer on PORT+1 (default {DEFAULT_PORT}; the "
        "default mode without a display); Ctrl-C, SIGTERM or SIGHUP stops it and its rerun server",
    )
    p.set_defaults(handler=run)


def ensure_rrd(args: argparse.Namespace) -> Path:
    """The .rrd to open, written from the run record first when needed."""
    from pinswarm.record.chunks import has_chunks
    from pinswarm.timeline import sinks

    src = Path(args.run)
    if src.is_file() and src.suffix == ".rrd":
        if args.arrows or args.force:
            raise UsageError("RUN_DIR: --arrows / --force need a run folder, not a .rrd file")
        return src
    if not src.is_dir():
        raise UsageError(f"RUN_DIR: {src} is not a run folder or a .rrd file")
    missing = [f for f in ("run.npz", "run.json") if not (src / f).exists()]
    if missing and not has_chunks(src):  # an unfinished run's chunks/ are a (partial) record too
        raise UsageError(f"RUN_DIR: {src} has no {' or '.join(missing)}")
    out = Path(args.out) if args.out else sinks.rrd_path_for(src)
    if args.out is None and not (args.force or args.arrows) and sinks.rrd_is_current(src):
        return out
    try:
        path = sinks.convert_run(src, out=out, arrows=args.arrows)
    except (ValueError, KeyError, OSError) as exc:
        raise UsageError(f"RUN_DIR: cannot convert {src}: {exc}") from exc
    print(f"wrote {path}", flush=True)
    return path


def choose_mode(args: argparse.Namespace, display: bool) -> str:
    """``convert`` | ``spawn`` | ``serve``."""
    if args.convert:
        return "convert"
    if args.serve is not None:
        return "serve"
    if args.spawn:
        if not display:
            raise UsageError("--spawn: no display here (DISPLAY / WAYLAND_DISPLAY unset); use --serve [PORT]")
        return "spawn"
    return "spawn" if display else "serve"


def run(args) -> int:
    from pinswarm.timeline import sinks

    mode = choose_mode(args, sinks.has_display())
    path = ensure_rrd(args)
    if mode == "convert":
        print(f"recording: {path}")
        return 0
    if mode == "spawn":
        sinks.spawn_viewer(path)
        print(f"opened {path} in a rerun viewer")
        return 0
    port = args.serve if args.serve is not None else DEFAULT_PORT
    try:
        sinks.serve_until_stopped(path, grpc_port=port, web_port=port + 1, banner=f"serving {path}")
    except (RuntimeError, TimeoutError, FileNotFoundError) as exc:
        print(f"pinswarm: error: {exc}", file=sys.stderr)
        return 1
    return 0
