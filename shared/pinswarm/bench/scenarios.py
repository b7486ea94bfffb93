"""``pinswarm bench --only scenarios [--baseline REV]``: real workloads, timed in each tree's own venv.

The workloads (:mod:`pinswarm.bench.workloads`) are built once, in the current tree. Each run is a fresh
process of a tree's own python: the engine workloads run the current tree's timing harness
(:mod:`pinswarm.bench.harness`, ``python -P harness.py``), the command workloads that tree's
``pinswarm``. With ``--baseline REV`` the commit REV is checked out in a temporary git worktree, its own
venv is built (``python -m venv``, ``pip install -e``; kept under
``~/.cache/pinswarm/bench-baseline/<sha>/venv`` for the next run, the worktree removed after each), and
the runs alternate current, baseline, current, baseline, ...: every speed-up is the median of the ratios
of the pairs (baseline time / current time, > 1 when the current tree is faster), measured in one run.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from pinswarm.bench import harness
from pinswarm.bench.measure import stats
from pinswarm.bench.workloads import command_workloads, engine_pairs, engine_workloads

GIT_TIMEOUT = 300.0  # s: one git command (worktree add/remove)
VENV_TIMEOUT = 300.0  # s: python -m venv
PIP_TIMEOUT = 1800.0  # s: pip install -e of the baseline (from the pip cache, about a minute)
LOCK_TIMEOUT = 1800.0  # s: another bench holding the same baseline's cache
RUN_TIMEOUT = 1800.0  # s: one timed run
STAMP = ".pinswarm-bench-baseline"

README_BEGIN = "<!-- bench-scenarios:begin (generated: pinswarm bench --readme BENCH.json) -->"
README_END = "<!-- bench-scenarios:end -->"


class BenchError(RuntimeError):
    """A tree could not be set up, or a run failed."""


# ------------------------------------------------------------------------------------------- trees


@dataclass
class Tree:
    """One tree the workloads are timed in: its python, its ``pinswarm`` and its commit."""

    label: str  # "current" or "baseline"
    python: str
    pinswarm: list[str]
    commit: str
    commit_date: str
    subject: str
    root: str | None
    dirty: bool = False

    def doc(self) -> dict:
        return asdict(self)

    @property
    def short(self) -> str:
        return self.commit[:7] + ("+dirty" if self.dirty else "")


def _git(root: str | Path, *args: str, timeout: float = GIT_TIMEOUT) -> str:
    proc = subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=timeout, check=False
    )
    if proc.returncode != 0:
        raise BenchError(f"git {' '.join(args)}: {proc.stderr.strip() or proc.stdout.strip()}")
    return proc.stdout.strip()


def _commit_info(root: str | Path, rev: str) -> tuple[str, str, str]:
    """(sha, committer date ISO, subject) of ``rev``."""
    out = _git(root, "show", "-s", "--format=%H%n%cI%n%s", f"{rev}^{{commit}}")
    sha, date, subject = (out.split("\n", 2) + ["", ""])[:3]
    return sha, date, subject


def _pinswarm_command(python: str) -> list[str]:
    script = Path(python).parent / "pinswarm"
    return [str(script)] if script.exists() else [python, "-m", "pinswarm.cli.main"]


def current_tree() -> Tree:
    """The tree this process runs from (its git root, when it is a checkout)."""
    here = Path(harness.__file__).resolve().parent
    try:
        root = _git(here, "rev-parse", "--show-toplevel", timeout=30)
        sha, date, subject = _commit_info(root, "HEAD")
        dirty = bool(_git(root, "status", "--porcelain", "--untracked-files=no", timeout=60))
    except (BenchError, OSError, subprocess.TimeoutExpired):
        root, sha, date, subject, dirty = None, "unknown", "", "", False
    return Tree("current", sys.executable, _pinswarm_command(sys.executable), sha, date, subject, root, dirty)


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pinswarm" / "bench-baseline"


@contextlib.contextmanager
def _locked(path: Path, timeout: float = LOCK_TIMEOUT) -> Iterator[None]:
    """An exclusive lock on ``path`` (one bench at a time per cached baseline), waited for at most
    ``timeout`` seconds."""
    with open(path, "w") as fh:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise BenchError(f"{path}: still locked by another bench after {timeout:.0f} s") from None
                time.sleep(1.0)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _registered_worktrees(root: str | Path) -> set[str]:
    out = _git(root, "worktree", "list", "--porcelain", timeout=60)
    return {line[len("worktree ") :] for line in out.splitlines() if line.startswith("worktree ")}


def _remove_worktree(root: str | Path, tree: Path) -> None:
    """Remove the baseline worktree at ``tree`` (and only it), registered or left over."""
    if str(tree) in _registered_worktrees(root) and tree.exists():
        _git(root, "worktree", "remove", "--force", str(tree))
    if tree.exists():
        shutil.rmtree(tree)


def _run_checked(cmd: list[str], timeout: float, what: str) -> None:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise BenchError(f"{what}: no end after {timeout:.0f} s") from None
    if proc.returncode != 0:
        raise BenchError(f"{what} failed (exit {proc.returncode}): {_tail(proc.stderr or proc.stdout)}")


@contextlib.contextmanager
def baseline_tree(
    rev: str, repo_root: str | Path, *, cache: Path | None = None, log: Callable[[str], None] = print
) -> Iterator[Tree]:
    """The commit ``rev`` of ``repo_root`` as a :class:`Tree`: checked out in a worktree with its own
    venv (built once per commit under ``cache``, editable on the worktree's fixed path), the worktree
    removed again on exit."""
    sha, date, subject = _commit_info(repo_root, rev)
    base = (cache or cache_root()) / sha
    base.mkdir(parents=True, exist_ok=True)
    tree, venv = base / "tree", base / "venv"
    python = str(venv / "bin" / "python")
    with _locked(base / "lock"):
        _remove_worktree(repo_root, tree)  # a leftover of a run that was killed
        log(f"baseline {sha[:7]}: git worktree add --detach {tree}")
        _git(repo_root, "worktree", "add", "-f", "--detach", str(tree), sha)
        try:
            if not (venv / STAMP).exists():
                shutil.rmtree(venv, ignore_errors=True)
                log(f"baseline {sha[:7]}: building its venv in {venv} (pip install -e, from the pip cache)")
                _run_checked([sys.executable, "-m", "venv", str(venv)], VENV_TIMEOUT, "python -m venv")
                pip = [python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
                _run_checked(
                    [*pip, "-e", str(tree)],
                    PIP_TIMEOUT,
                    f"pip install -e {tree}",
                )
                (venv / STAMP).write_text(sha + "\n")
            else:
                log(f"baseline {sha[:7]}: reusing its venv {venv}")
            yield Tree("baseline", python, _pinswarm_command(python), sha, date, subject, str(tree))
        finally:
            _remove_worktree(repo_root, tree)
            log(f"baseline {sha[:7]}: worktree removed")


# -------------------------------------------------------------------------------------------- runs


def _tail(text: str, lines: int = 8) -> str:
    return "\n".join((text or "").strip().splitlines()[-lines:])


def _env(tree: Tree) -> dict:
    """The environment of a tree's runs: its venv first on PATH, nothing pointing at another tree."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    bindir = str(Path(tree.python).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    env["VIRTUAL_ENV"] = str(Path(bindir).parent)
    return env


def run_harness(tree: Tree, spec_path: Path, out_path: Path, workdir: Path, timeout: float = RUN_TIMEOUT):
    """One engine run of ``spec_path`` by ``tree``'s python; the harness's JSON."""
    cmd = [tree.python, "-P", str(Path(harness.__file__).resolve()), str(spec_path), str(out_path)]
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, cwd=workdir, env=_env(tree), check=False
        )
    except subprocess.TimeoutExpired:
        raise BenchError(f"{tree.label}: harness run had no end after {timeout:.0f} s") from None
    if proc.returncode != 0:
        raise BenchError(f"{tree.label}: harness exit {proc.returncode}: {_tail(proc.stderr)}")
    result = json.loads(out_path.read_text())
    if tree.root and not Path(result["engine_source"]).resolve().is_relative_to(Path(tree.root).resolve()):
        raise BenchError(f"{tree.label}: ran {result['engine_source']}, not the tree at {tree.root}")
    return result


def run_command(tree: Tree, argv: list[str], out: Path, workdir: Path, timeout: float = RUN_TIMEOUT) -> dict:
    """Wall time of one whole ``pinswarm`` command of ``tree`` (``{out}`` in argv: ``out``)."""
    cmd = [*tree.pinswarm, *(a.replace("{out}", str(out)) for a in argv)]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, cwd=workdir, env=_env(tree), check=False
        )
    except subprocess.TimeoutExpired:
        raise BenchError(f"{tree.label}: `{' '.join(argv)}` had no end after {timeout:.0f} s") from None
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise BenchError(f"{tree.label}: `{' '.join(cmd)}` exit {proc.returncode}: {_tail(proc.stderr)}")
    return {"seconds": seconds, "exit": proc.returncode}


def speedup(current_s: list[float], baseline_s: list[float]) -> dict:
    """Per-pair speed-ups (baseline time / current time, run for run) and their median, min, max."""
    if len(current_s) != len(baseline_s) or not current_s:
        raise ValueError("speed-ups need as many current as baseline runs, at least one")
    ratios = [b / c for c, b in zip(current_s, baseline_s, strict=True)]
    return {**stats(ratios), "per_pair": ratios}


def engine_figures(runs: list[dict]) -> dict:
    """ticks/s, agent-steps/s and real-time factor (median, min, max over runs) and the phase split
    of the instrumented run."""
    first = runs[0]
    n, ticks, dt = first["n_agents"], first["ticks"], first["dt"]
    secs = [r["seconds"] for r in runs]
    out = {
        "n_agents": n,
        "ticks": ticks,
        "dt": dt,
        "delay_ticks": first.get("delay_ticks"),
        "seconds": stats(secs),
        "ms_per_tick": stats([1e3 * s / ticks for s in secs]),
        "ticks_per_s": stats([ticks / s for s in secs]),
        "agent_steps_per_s": stats([n * ticks / s for s in secs]),
        "real_time_factor": stats([ticks * dt / s for s in secs]),
        "build_s": stats([r["build_s"] for r in runs]),
    }
    phased = [r["phases"] for r in runs if "phases" in r]
    if phased:
        out["phases"] = phased[0]
    return out


def _pairs(trees: list[Tree], pairs: int) -> Iterator[tuple[int, Tree]]:
    """Run order: pair by pair, current then baseline (A B A B ...)."""
    for i in range(pairs):
        for tree in trees:
            yield i, tree


def time_engine(spec: dict, trees: list[Tree], pairs: int, workdir: Path, log: Callable[[str], None]) -> dict:
    """Time one engine workload in every tree, alternating; the first pair also measures the phases."""
    name = spec["name"]
    runs: dict[str, list[dict]] = {t.label: [] for t in trees}
    for i, tree in _pairs(trees, pairs):
        spec_path = workdir / f"{name}-{i}.json"
        spec_path.write_text(json.dumps({**spec, "phases": i == 0}))
        out = workdir / f"{name}-{tree.label}-{i}.out.json"
        runs[tree.label].append(run_harness(tree, spec_path, out, workdir))
        r = runs[tree.label][-1]
        ms = 1e3 * r["seconds"] / r["ticks"]
        log(f"scenarios: {name} pair {i + 1}/{pairs} {tree.label}: {ms:.2f} ms/tick")
    entry = {
        "name": name,
        "label": spec["label"],
        "about": spec.get("about", {}),
        "warmup": spec["warmup"],
        "pairs": pairs,
        **{label: engine_figures(rs) for label, rs in runs.items()},
    }
    if "baseline" in runs:
        entry["speedup"] = speedup(
            [r["seconds"] for r in runs["current"]], [r["seconds"] for r in runs["baseline"]]
        )
    return entry


def time_command(cmd: dict, trees: list[Tree], workdir: Path, log: Callable[[str], None]) -> dict:
    """Time one whole command in every tree, alternating."""
    name, pairs = cmd["name"], cmd["pairs"]
    secs: dict[str, list[float]] = {t.label: [] for t in trees}
    for i, tree in _pairs(trees, pairs):
        out = workdir / f"{name}-{tree.label}-{i}"
        secs[tree.label].append(run_command(tree, cmd["argv"], out, workdir)["seconds"])
        shutil.rmtree(out, ignore_errors=True)
        log(f"scenarios: {name} pair {i + 1}/{pairs} {tree.label}: {secs[tree.label][-1]:.2f} s")
    entry = {
        "name": name,
        "label": cmd["label"],
        "argv": cmd["argv"],
        "pairs": pairs,
        **{label: {"seconds": stats(s)} for label, s in secs.items()},
    }
    if "baseline" in secs:
        entry["speedup"] = speedup(secs["current"], secs["baseline"])
    return entry


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def scenarios_bench(
    quick: bool,
    baseline: str | None = None,
    *,
    log: Callable[[str], None] | None = None,
    only: set[str] | None = None,
) -> dict:
    """Every workload (or the names in ``only``) in the current tree and, with ``baseline``, in that
    commit side by side. A workload that fails in a tree is reported with its error; the rest go on."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    current = current_tree()
    doc: dict = {
        "quick": quick,
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "loadavg_start": _loadavg(),
        "current": current.doc(),
        "baseline": None,
        "baseline_rev": baseline,
        "phase_notes": harness.PHASE_NOTES,
        "engine": [],
        "commands": [],
    }
    log("scenarios: generating the workloads (mission maps)")
    specs = engine_workloads(quick, only)
    cmds = [c for c in command_workloads(quick) if only is None or c["name"] in only]
    if baseline is not None and current.root is None:
        raise BenchError("--baseline needs the current tree to be a git checkout")
    with contextlib.ExitStack() as stack:
        workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="pinswarm-bench-")))
        trees = [current]
        if baseline is not None:
            base = stack.enter_context(baseline_tree(baseline, current.root, log=log))
            doc["baseline"] = base.doc()
            trees.append(base)
        for spec in specs:
            try:
                doc["engine"].append(time_engine(spec, trees, engine_pairs(quick), workdir, log))
            except BenchError as exc:
                doc["engine"].append({"name": spec["name"], "label": spec["label"], "error": str(exc)})
        for cmd in cmds:
            try:
                doc["commands"].append(time_command(cmd, trees, workdir, log))
            except BenchError as exc:
                doc["commands"].append({"name": cmd["name"], "label": cmd["label"], "error": str(exc)})
    doc["loadavg_end"] = _loadavg()
    return doc


# ------------------------------------------------------------------------------------------ report

PHASE_COLUMNS = (*harness.PHASE_NAMES, "other")


def _ratio(s: dict) -> str:
    return f"{s['median']:.2f}x [{s['min']:.2f}, {s['max']:.2f}]"


def _phase_line(label: str, ph: dict) -> str:
    ms = ph["ms_per_tick"]
    cells = " ".join(f"{ms[p]:>10.3f}" if p in ms else f"{'n/a':>10}" for p in PHASE_COLUMNS)
    return f"    {label:<9}{cells} {ph['total_ms_per_tick']:>12.3f}"


def _engine_lines(doc: dict, base: dict | None) -> list[str]:
    lines: list[str] = []
    lines.append(
        f"  {'workload':<26} {'N':>6} {'ticks':>6} {'ticks/s':>9} {'agent-steps/s':>14} {'RTF':>7} "
        f"{'ms/tick':>8}" + (f"  {'baseline ms/tick':>16}  speed-up [min, max]" if base else "")
    )
    for e in doc["engine"]:
        if "error" in e:
            lines.append(f"  {e['name']:<26} error: {e['error']}")
            continue
        c = e["current"]
        row = (
            f"  {e['name']:<26} {c['n_agents']:>6} {c['ticks']:>6} {c['ticks_per_s']['median']:>9,.1f} "
            f"{c['agent_steps_per_s']['median']:>14,.0f} {c['real_time_factor']['median']:>7.2f} "
            f"{c['ms_per_tick']['median']:>8.3f}"
        )
        if base:
            row += f"  {e['baseline']['ms_per_tick']['median']:>16.3f}  {_ratio(e['speedup'])}"
        lines.append(row)
    runs = next((e["pairs"] for e in doc["engine"] if "pairs" in e), 0)
    lines.append(f"  RTF: real-time factor (simulated s per wall s); {runs} runs per tree, medians")
    lines.append(
        "  time per tick by phase, ms (one instrumented run per tree; 'instr. total' is that run's tick):"
    )
    for e in doc["engine"]:
        if "error" in e or "phases" not in e["current"]:
            continue
        lines.append(f"  {e['name']}")
        lines.append(f"    {'':<9}" + " ".join(f"{p:>10}" for p in PHASE_COLUMNS) + f" {'instr. total':>12}")
        for label in ("current", "baseline"):
            if label in e and "phases" in e[label]:
                lines.append(_phase_line(label, e[label]["phases"]))
                missing = e[label]["phases"].get("missing") or {}
                for phase, why in missing.items():
                    lines.append(f"    {label}: phase {phase} not measured ({why}); its time is in 'other'")
    return lines


def format_scenarios(doc: dict) -> str:
    """The plain-text table of a :func:`scenarios_bench` result."""
    cur, base = doc["current"], doc.get("baseline")
    head = f"scenarios (real workloads, each tree in its own venv; current {cur['commit'][:7]}"
    if cur.get("dirty"):
        head += "+dirty"
    if base:
        head += f" vs baseline {base['commit'][:7]}, runs alternating current/baseline"
    head += f"; load average {_load(doc)})"
    lines = [head]
    if doc["engine"]:
        lines += _engine_lines(doc, base)
    for e in doc["commands"]:
        if "error" in e:
            lines.append(f"  command {e['name']}: error: {e['error']}")
            continue
        s = e["current"]["seconds"]
        row = f"  command `{' '.join(_shown_argv(e['argv']))}`: {s['median']:.2f} s median of {s['repeats']}"
        if base:
            b = e["baseline"]["seconds"]
            row += f"; baseline {b['median']:.2f} s; speed-up {_ratio(e['speedup'])}"
        lines.append(row)
    return "\n".join(lines)


def _shown_argv(argv: list[str]) -> list[str]:
    """The argv as a user types it: without the bench's --out, --quiet."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a == "--out":
            skip = True
            continue
        if a == "--quiet":
            continue
        out.append(a)
    return ["pinswarm", *out]


def _load(doc: dict) -> str:
    a, b = doc.get("loadavg_start"), doc.get("loadavg_end")
    if not a:
        return "n/a"
    return f"{a[0]:.1f}" + (f"-{b[0]:.1f}" if b else "")


# ------------------------------------------------------------------------------------------ README


def _num(x: float) -> str:
    """A figure as the README writes it: thousands apart by a space, one decimal below 100."""
    return f"{x:.1f}" if abs(x) < 100 else f"{x:,.0f}".replace(",", " ")


def _count(n: int) -> str:
    return f"{n:,}".replace(",", " ")


def readme_rows(doc: dict) -> list[str]:
    """The README's speed table (markdown lines) from a :func:`scenarios_bench` result."""
    cur, base = doc["current"], doc.get("baseline")
    flags = " --quick" if doc.get("quick") else ""
    if base:
        flags += f" --baseline {doc.get('baseline_rev') or base['commit'][:7]}"
    commit_date = (cur.get("commit_date") or "")[:10]
    intro = (
        f"Real workloads, `pinswarm bench --only scenarios{flags}` at commit `{cur['commit'][:7]}`"
        + ("+dirty" if cur.get("dirty") else "")
        + f" ({commit_date}), run {doc['date']}, load average {_load(doc)} on the shared 2 cores"
    )
    if base:
        intro += (
            f"; beside the baseline `{base['commit'][:7]}` ({(base.get('commit_date') or '')[:10]}), each in "
            "its own venv, the runs alternating: a speed-up is the median of the per-pair ratios "
            "(baseline time / current time) [min, max]"
        )
    intro += ". Engine workloads: the in-process engine, record in memory; phases from an instrumented run."
    phases = " / ".join(PHASE_COLUMNS)
    vs = f"vs `{base['commit'][:7]}`" if base else "vs baseline"
    lines = [
        intro,
        "",
        f"| workload | figure | ms per tick: {phases} | {vs} |",
        "|---|---|---|---|",
    ]
    for e in doc["engine"]:
        if "error" in e:
            lines.append(f"| {e['label']} | error: {e['error'].splitlines()[0]} | | |")
            continue
        c = e["current"]
        figure = (
            f"{_num(c['ticks_per_s']['median'])} ticks/s, {_num(c['agent_steps_per_s']['median'])} "
            f"agent-steps/s, real-time factor {c['real_time_factor']['median']:.1f} "
            f"({_count(c['ticks'])} ticks)"
        )
        ph = c.get("phases")
        split = ""
        if ph:
            split = " / ".join(f"{ph['ms_per_tick'].get(p, float('nan')):.2f}" for p in PHASE_COLUMNS)
        ratio = (
            f"{_ratio(e['speedup'])} ({_num(e['baseline']['ticks_per_s']['median'])} ticks/s)"
            if "speedup" in e
            else ""
        )
        lines.append(f"| {e['label']} | {figure} | {split} | {ratio} |")
    for e in doc["commands"]:
        if "error" in e:
            lines.append(f"| {e['label']} | error: {e['error'].splitlines()[0]} | | |")
            continue
        s = e["current"]["seconds"]
        ratio = ""
        if "speedup" in e:
            ratio = f"{_ratio(e['speedup'])} ({e['baseline']['seconds']['median']:.2f} s)"
        cmd = " ".join(_shown_argv(e["argv"]))
        figure = f"{s['median']:.2f} s (median of {s['repeats']})"
        lines.append(f"| `{cmd}` (whole command) | {figure} | | {ratio} |")
    return lines


def update_readme(text: str, doc: dict) -> str:
    """``text`` with the lines between :data:`README_BEGIN` and :data:`README_END` regenerated."""
    try:
        start = text.index(README_BEGIN) + len(README_BEGIN)
        end = text.index(README_END, start)
    except ValueError:
        raise ValueError(f"no {README_BEGIN!r} ... {README_END!r} block to regenerate") from None
    return text[:start] + "\n" + "\n".join(readme_rows(doc)) + "\n" + text[end:]
