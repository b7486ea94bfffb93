"""Where recordings go: a ``.rrd`` file next to ``run.npz``, a native viewer, or a loopback server.

Every server binds 127.0.0.1 only. Serving uses the ``rerun`` executable shipped with ``rerun-sdk``
(``--bind 127.0.0.1``): the Python SDK's own web-viewer server binds every interface. The web viewer's
page is served by :class:`pinswarm.timeline.web_viewer.ViewerPage` in front of rerun's, and no rerun
child reports analytics, so the viewer makes no request off the host (see that module).

A server never outlives the command that started it: :meth:`Served.wait` stops it on Ctrl-C and on
SIGTERM / SIGHUP, and on Linux every server child gets ``PR_SET_PDEATHSIG`` so that it ends even when its
parent is killed outright (SIGKILL). Native viewers (``spawn``) are detached on purpose and stay open.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pinswarm.timeline import entities as ent

LOOPBACK = "127.0.0.1"


# ------------------------------------------------------------------------------------------------- files


def rrd_path_for(run_dir: str | os.PathLike) -> Path:
    return Path(run_dir) / ent.RRD_NAME


def write_rrd(
    path: str | os.PathLike,
    arrays: Mapping[str, np.ndarray],
    doc: Mapping[str, Any],
    *,
    arrows: bool = False,
    tick_latency: np.ndarray | None = None,
) -> Path:
    """Write the recording of a run record to ``path`` (atomically: a temporary file, then a rename)."""
    import rerun as rr

    from pinswarm.timeline.logger import default_blueprint, log_run, new_recording, scenario_from_doc

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    sc = scenario_from_doc(doc)
    rec = new_recording(sc, wiring=doc.get("wiring"))
    try:
        blueprint = default_blueprint(sc, tick_latency=tick_latency is not None)
        rec.set_sinks(rr.FileSink(str(tmp)), default_blueprint=blueprint)
        log_run(rec, arrays, doc, arrows=arrows, tick_latency=tick_latency, scenario=sc)
        rec.flush()
        rec.disconnect()
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


def convert_run(
    run_dir: str | os.PathLike, *, out: str | os.PathLike | None = None, arrows: bool = False
) -> Path:
    """``RUN_DIR/run.npz`` + ``run.json`` -> ``RUN_DIR/run.rrd`` (or ``out``)."""
    from pinswarm.record import load_run

    arrays, doc = load_run(run_dir)
    return write_rrd(out or rrd_path_for(run_dir), arrays, doc, arrows=arrows)


def rrd_is_current(run_dir: str | os.PathLike) -> bool:
    """True when ``run.rrd`` exists and is newer than ``run.npz`` and ``run.json``."""
    d = Path(run_dir)
    rrd = rrd_path_for(d)
    if not rrd.exists():
        return False
    m = rrd.stat().st_mtime_ns
    return all(not (d / f).exists() or (d / f).stat().st_mtime_ns <= m for f in ("run.npz", "run.json"))


# ------------------------------------------------------------------------------------------------ viewer


def rerun_executable() -> str:
    """The ``rerun`` viewer/CLI binary of the installed ``rerun-sdk`` (``RERUN_CLI_PATH`` overrides)."""
    if os.environ.get("RERUN_CLI_PATH"):
        return os.environ["RERUN_CLI_PATH"]
    try:
        import rerun_cli

        base = Path(rerun_cli.__file__).parent
        suffix = ".exe" if sys.platform.startswith("win") else ""
        candidates = [base / "Rerun.app" / "Contents" / "MacOS" / "Rerun", base / f"rerun{suffix}"]
        for c in candidates:
            if c.exists():
                return str(c)
    except ImportError:
        pass
    found = shutil.which("rerun")
    if found:
        return found
    raise FileNotFoundError("the rerun executable was not found (install rerun-sdk, or set RERUN_CLI_PATH)")


def has_display() -> bool:
    """Whether a native viewer window can open (X11 / Wayland display on Linux; always on macOS, Windows)."""
    if sys.platform.startswith("linux") or "bsd" in sys.platform:
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def check_free(port: int) -> None:
    """Raise RuntimeError when 127.0.0.1:``port`` is taken (before starting a server on it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((LOOPBACK, int(port)))
        except OSError as exc:
            raise RuntimeError(f"port {port} on {LOOPBACK} is in use ({exc.strerror})") from None


def _wait_listening(port: int, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(
                f"the rerun server exited with code {proc.returncode} (is port {port} in use?)"
            )
        try:
            with socket.create_connection((LOOPBACK, port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"the rerun server did not listen on {LOOPBACK}:{port} within {timeout:g} s")


def grpc_url(port: int) -> str:
    return f"rerun+http://{LOOPBACK}:{int(port)}/proxy"


def web_url(web_port: int, grpc_port: int) -> str:
    from pinswarm.timeline.web_viewer import viewer_url

    return viewer_url(web_port, grpc_port)


def _server_popen(cmd: list[str], **kw) -> subprocess.Popen:
    """A loopback server child that ends with this process (module docstring)."""
    from pinswarm.services.launcher import _die_with_parent  # the launcher's PR_SET_PDEATHSIG hook

    linux = sys.platform.startswith("linux")
    return subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        env=_server_env(),
        preexec_fn=_die_with_parent if linux else None,  # noqa: PLW1509 - no threads hold locks here
        **kw,
    )


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


@contextlib.contextmanager
def signals_as_interrupt():
    """Within: SIGTERM and SIGHUP raise KeyboardInterrupt, as Ctrl-C does (main thread only), so that the
    ``finally`` blocks that stop a server run for them too."""
    import threading

    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {s: signal.signal(s, _raise_interrupt) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@dataclass
class Served:
    """A running loopback server (a ``rerun`` process, and the viewer page in front of its web server);
    ``stop()`` ends them (also on ``with`` exit)."""

    processes: list[subprocess.Popen]
    grpc_url: str | None
    web_url: str | None
    pages: list = field(default_factory=list)  # ViewerPage servers (threads of this process)

    def stop(self, timeout: float = 5.0) -> None:
        for page in self.pages:
            page.stop()
        self.pages = []
        for p in self.processes:
            if p.poll() is None:
                p.terminate()
        for p in self.processes:
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout)

    def wait(self) -> None:
        """Block until the server ends, Ctrl-C, SIGTERM or SIGHUP; then stop it (its children too)."""
        with signals_as_interrupt():
            try:
                while all(p.poll() is None for p in self.processes):
                    time.sleep(0.2)
            except KeyboardInterrupt:
                pass
            finally:
                self.stop()

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _server_env() -> dict[str, str]:
    """A rerun child's environment: quiet logs, rerun's analytics off for it (``web_viewer.rerun_env``)."""
    from pinswarm.timeline.web_viewer import rerun_env

    return rerun_env()


def start_viewer_page(
    web_port: int, upstream_port: int, grpc_port: int, proc: subprocess.Popen, timeout: float
):
    """Once rerun's web-viewer server listens on the private ``upstream_port``: the page pinswarm serves
    on ``web_port`` in front of it (``web_viewer.ViewerPage``)."""
    from pinswarm.timeline.web_viewer import ViewerPage

    _wait_listening(int(upstream_port), proc, timeout)
    try:
        return ViewerPage(web_port, upstream_port, grpc_port)
    except OSError as exc:
        raise RuntimeError(f"port {web_port} on {LOOPBACK} is in use ({exc.strerror})") from None


def serve_rrd(
    path: str | os.PathLike,
    *,
    grpc_port: int | None = None,
    web_port: int | None = None,
    web: bool = True,
    timeout: float = 20.0,
) -> Served:
    """Serve a ``.rrd`` on 127.0.0.1: gRPC on ``grpc_port`` and, with ``web``, the web viewer on
    ``web_port`` (free ports when None). Returns at once; the caller prints the URLs and stops it."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(path)
    grpc_port = free_port() if grpc_port is None else int(grpc_port)
    check_free(grpc_port)
    cmd = [rerun_executable(), "--bind", LOOPBACK, "--port", str(grpc_port)]
    if web:
        web_port = free_port() if web_port is None else int(web_port)
        check_free(web_port)
        upstream = free_port()  # rerun's own web server: private, behind the viewer page
        cmd += ["--serve-web", "--web-viewer-port", str(upstream)]
    else:
        cmd += ["--serve-grpc"]
    cmd.append(str(path))
    proc = _server_popen(cmd)
    served = Served([proc], grpc_url(grpc_port), web_url(web_port, grpc_port) if web else None)
    try:
        _wait_listening(grpc_port, proc, timeout)
        if web:
            served.pages.append(start_viewer_page(web_port, upstream, grpc_port, proc, timeout))
    except BaseException:
        served.stop()
        raise
    return served


def serve_until_stopped(
    path: str | os.PathLike, *, grpc_port: int, web_port: int, banner: str | None = None
) -> None:
    """Serve a ``.rrd`` (:func:`serve_rrd`), print ``banner`` and the URLs, and block until the server
    ends, Ctrl-C, SIGTERM or SIGHUP -- whenever one comes, the server is stopped before this returns.
    Errors of :func:`serve_rrd` propagate."""
    with signals_as_interrupt():
        try:
            served = serve_rrd(path, grpc_port=grpc_port, web_port=web_port)
            try:
                if banner:
                    print(banner)
                print_served(served)
                served.wait()
            finally:
                served.stop()
        except KeyboardInterrupt:
            pass


def spawn_viewer(path: str | os.PathLike) -> subprocess.Popen:
    """Open a ``.rrd`` in a native viewer (detached; its own server binds 127.0.0.1)."""
    cmd = [rerun_executable(), "--bind", LOOPBACK, str(path)]
    return subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env=_server_env(),
    )


def print_served(served: Served, out=None) -> None:
    out = out or sys.stdout
    if served.web_url:
        print(f"  web viewer: {served.web_url}", file=out)
    if served.grpc_url:
        print(f"  native viewer: rerun {served.grpc_url}", file=out)
    print("  serving on 127.0.0.1 only; Ctrl-C to stop", file=out, flush=True)


# ---------------------------------------------------------------------------------------- live streams


def attach_sinks(
    rec,
    scenario,
    *,
    rrd_path: str | os.PathLike | None = None,
    serve_port: int | None = None,
    web_port: int | None = None,
    spawn: bool = False,
    tick_latency: bool = False,
) -> Served | None:
    """Give a live stream its sinks (for a recorder that logs tick by tick with ``TickLogger``).

    ``rrd_path``: a file. ``serve_port``: a gRPC server on 127.0.0.1:``serve_port`` inside this process,
    plus a loopback web viewer on ``web_port`` when given. ``spawn``: a native viewer streamed to over
    loopback (needs a display). Returns the helper processes to stop (None when there are none).
    """
    import rerun as rr

    from pinswarm.timeline.logger import default_blueprint

    sinks = []
    procs: list[subprocess.Popen] = []
    url = None
    if rrd_path is not None:
        Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(rrd_path)))
    if serve_port is not None:
        check_free(serve_port)
        sinks.append(rr.GrpcServerSink(bind_ip=LOOPBACK, port=int(serve_port)))
        url = grpc_url(serve_port)
    if spawn:
        if not has_display():
            raise RuntimeError("spawn: no display here (DISPLAY / WAYLAND_DISPLAY unset); serve instead")
        port = free_port()
        procs.append(
            subprocess.Popen(
                [rerun_executable(), "--bind", LOOPBACK, "--port", str(port)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
                env=_server_env(),
            )
        )
        _wait_listening(port, procs[-1], 20.0)
        sinks.append(rr.GrpcSink(grpc_url(port)))
    if not sinks:
        raise ValueError("attach_sinks: no sink asked for")
    rec.set_sinks(*sinks, default_blueprint=default_blueprint(scenario, tick_latency=tick_latency))
    wurl = None
    pages = []
    if serve_port is not None and web_port is not None:
        upstream = free_port()
        proc = _server_popen(
            [rerun_executable(), "--bind", LOOPBACK, "--serve-web", "--web-viewer-port", str(upstream), url]
        )
        procs.append(proc)
        pages.append(start_viewer_page(web_port, upstream, serve_port, proc, 20.0))
        wurl = web_url(web_port, serve_port)
    if not procs and url is None:
        return None
    return Served(procs, url, wurl, pages)


# ------------------------------------------------------------------------------- pinswarm simulate --rerun


def port_number(text: str) -> int:
    """argparse type: a TCP port 1..65534 (PORT+1 must exist too)."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 1 <= port <= 65534:
        raise argparse.ArgumentTypeError(f"port must be in 1..65534, got {port}")
    return port


def add_rerun_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--rerun``, ``--rerun-serve PORT``, ``--rerun-spawn``, ``--rerun-arrows`` to a parser."""
    g = parser.add_argument_group("rerun recording")
    g.add_argument(
        "--rerun", action="store_true", help="also write OUT/run.rrd, a rerun recording of the run"
    )
    g.add_argument(
        "--rerun-serve",
        type=port_number,
        metavar="PORT",
        default=None,
        help="after the run, serve the recording on 127.0.0.1 (gRPC on PORT, web viewer on PORT+1), print "
        "the URL and wait for Ctrl-C (implies --rerun)",
    )
    g.add_argument(
        "--rerun-spawn",
        action="store_true",
        help="after the run, open the recording in a native rerun viewer (needs a display; implies --rerun)",
    )
    g.add_argument(
        "--rerun-arrows", action="store_true", help="add velocity and control arrows to the recording"
    )


def rerun_requested(args: argparse.Namespace) -> bool:
    """Whether any rerun option (``--rerun``, ``--rerun-serve``, ``--rerun-spawn``) was given."""
    return bool(
        getattr(args, "rerun", False)
        or getattr(args, "rerun_serve", None) is not None
        or getattr(args, "rerun_spawn", False)
    )


def write_rerun_for_run(
    out_dir: str | os.PathLike,
    arrays: Mapping[str, np.ndarray],
    doc: Mapping[str, Any],
    args: argparse.Namespace,
) -> Path | None:
    """After ``write_run``: write ``OUT/run.rrd`` if asked, then spawn a viewer or serve it (blocking
    until Ctrl-C). Returns the ``.rrd`` path (None when no rerun option was given)."""
    serve = getattr(args, "rerun_serve", None)
    spawn = bool(getattr(args, "rerun_spawn", False))
    if not rerun_requested(args):
        return None
    path = write_rrd(rrd_path_for(out_dir), arrays, doc, arrows=bool(getattr(args, "rerun_arrows", False)))
    print(f"  wrote {path} (open it with: pinswarm view {out_dir})", flush=True)
    if spawn:
        if has_display():
            spawn_viewer(path)
            print("  opened a rerun viewer", flush=True)
        else:
            print(
                "pinswarm: no display for a viewer; use --rerun-serve PORT or `pinswarm view --serve`",
                file=sys.stderr,
            )
    if serve is not None:
        try:
            serve_until_stopped(path, grpc_port=serve, web_port=serve + 1)
        except (RuntimeError, TimeoutError, FileNotFoundError) as exc:
            print(f"pinswarm: error: --rerun-serve: {exc}", file=sys.stderr)
            raise SystemExit(1) from None
    return path
