"""Shared machinery of the studies: seeds, the parallel runner, measuring a run, writing the output folder.

* Seeds: run ``i`` of a study draws everything from ``iteration_seed(seed, study, i)``, a child stream of
  the study seed (:func:`pinswarm.seeding.child_seed`), so a run's numbers depend on ``(seed, i)`` only —
  never on ``--jobs``, the order runs finish in, or which other runs were asked for.
* Runner: :func:`run_tasks` maps a top-level function over task descriptions, in this process
  (``jobs = 1``) or in a ``spawn`` pool of ``jobs`` workers with one BLAS thread each, with a tqdm bar on
  stderr; results come back in task order. With ``cluster`` (a Dask scheduler address) the same tasks
  run on that cluster's workers (:mod:`pinswarm.experiments.cluster`), with the same results.
  :func:`run_batches` does the same for batches of runs that
  share one :class:`~pinswarm.engine.batched.BatchedEngine` (bit-identical to running them alone).
* Output: ``results.json`` (sorted keys, no wall-clock content: same seed and code, same bytes; ``code``
  fingerprints the core's sources), PNG figures,
  ``report.md``; the wall time goes to ``timing.json`` and the terminal only.

The study protocol. Every study module (``pin_selection``, ``navigation``, ``fragmentation``,
``delay``, ``missions``) provides

* ``Config`` — a frozen :class:`StudyConfig` dataclass of what changes the numbers, with ``command(out)``
  (the CLI line that regenerates them, rendered from the fields) and ``announce()`` (the run's first
  line: what will run, defaults stated);
* ``run(config, *, jobs, progress, out, cluster) -> StudyOutput`` — results, figure writers, report text;
* ``headline(results) -> list[str]`` — the few lines the CLI prints (the CLI knows no result keys).

A study of runs of the in-process engine describes them once in a :class:`Study` (how a task becomes a
scenario, how a finished run is measured, which tasks may share a batch, the study's tasks and their
analysis); it simulates tasks alone or batched, over worker processes, derives the seeds of its
bootstrap intervals, and :meth:`Study.run_study` is the module's ``run``. Its report lives in a module
of its own (``<study>_report``) that formats the results document and imports nothing of its study: the
study passes its vocabulary (labels, names) in, so the study imports its report and never the reverse.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import shlex
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

from pinswarm.experiments.code_version import source_fingerprint
from pinswarm.experiments.defaults import default_jobs
from pinswarm.progress import progress_bar
from pinswarm.record import dumps_json
from pinswarm.seeding import child_seed

__all__ = [
    "BLAS_ENV",
    "PAPER_MODEL",
    "PAPER_MODEL_NOTE",
    "REPLAYABLE",
    "Study",
    "StudyConfig",
    "StudyOutput",
    "TaskError",
    "bootstrap_seed",
    "default_jobs",
    "fmt",
    "fmt_ci",
    "fmt_p",
    "iteration_seed",
    "omit_default",
    "render_command",
    "run_batches",
    "run_tasks",
    "simulate_alone",
    "simulate_in_batch",
    "source_fingerprint",
    "write_output",
]

# The paper studies run the literal paper model (no safety layer; docs/choices.md), as scenario overrides.
PAPER_MODEL = {"params.model": "paper"}
PAPER_MODEL_NOTE = (
    'Runs use the literal paper model (`params.model = "paper"`: eq 17 as written, no safety layer), '
    "so that the figures stay comparable with the paper's."
)

BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def iteration_seed(seed: int, study: str, i: int) -> int:
    """The scenario seed of run ``i`` of ``study`` under the study seed (a 32-bit int, readable in "
    "reports)."""
    return child_seed(int(seed), "experiment", study, int(i)) % (2**32)


class TaskError(RuntimeError):
    """A run of a study failed; the message names the task."""


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """Spawned workers inherit ``os.environ``: set one BLAS thread for them, restore the parent's after."""
    saved = {k: os.environ.get(k) for k in BLAS_ENV}
    for k in BLAS_ENV:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _call(item: tuple[int, Callable[[Any], Any], Any]) -> tuple[int, Any]:
    idx, func, task = item
    try:
        return idx, func(task)
    except Exception as exc:  # re-raised in the parent with the task that failed
        raise TaskError(f"run {idx} ({task!r}) failed: {type(exc).__name__}: {exc}") from None


def _unordered(call: Callable[[Any], Any], items: list[Any], *, jobs: int, cluster: str | None, desc: str):
    """``call(item)`` of every item, yielded as they complete: in this process (``jobs = 1``), in a
    ``spawn`` pool of ``jobs`` workers with one BLAS thread each, or on the Dask scheduler ``cluster``."""
    if cluster is not None:
        from pinswarm.experiments.cluster import map_unordered

        yield from map_unordered(call, items, cluster, desc=desc)
    elif jobs <= 1 or len(items) <= 1:
        for item in items:
            yield call(item)
    else:
        ctx = mp.get_context("spawn")
        with _single_threaded_blas(), ctx.Pool(processes=min(jobs, len(items))) as pool:
            yield from pool.imap_unordered(call, items, chunksize=1)


def _progress(total: int, desc: str, progress: bool):
    """The study's bar of runs (:func:`pinswarm.progress.progress_bar`: on a terminal, after 2 s)."""
    return progress_bar(total, desc=desc, unit="run", enabled=progress, leave=True)


def run_tasks(
    func: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    jobs: int = 1,
    desc: str = "runs",
    progress: bool = True,
    cluster: str | None = None,
) -> list[Any]:
    """``[func(t) for t in tasks]``, in ``jobs`` worker processes (or on the Dask scheduler at address
    ``cluster``: :mod:`pinswarm.experiments.cluster`), with a progress bar on stderr.

    ``func`` must be a module-level function and the tasks picklable. Results are returned in task order
    whatever order the workers finish in; a failing task raises :class:`TaskError`.
    """
    tasks = list(tasks)
    results: list[Any] = [None] * len(tasks)
    items = [(i, func, t) for i, t in enumerate(tasks)]
    with _progress(len(tasks), desc, progress) as bar:
        for idx, res in _unordered(_call, items, jobs=jobs, cluster=cluster, desc=desc):
            results[idx] = res
            bar.update(1)
    return results


BATCH_RUNS = 50  # runs stacked in one BatchedEngine (bit-identical to running them one by one)


def _call_batch(item: tuple[list[int], Callable[[list[Any]], list[Any]], list[Any]]) -> tuple[list[int], Any]:
    idxs, func, tasks = item
    try:
        return idxs, func(tasks)
    except Exception as exc:
        raise TaskError(f"runs {idxs[0]}..{idxs[-1]} failed: {type(exc).__name__}: {exc}") from None


def run_batches(
    func: Callable[[list[Any]], list[Any]],
    tasks: Sequence[Any],
    *,
    key: Callable[[Any], Hashable],
    jobs: int = 1,
    desc: str = "runs",
    progress: bool = True,
    batch_size: int = BATCH_RUNS,
    cluster: str | None = None,
) -> list[Any]:
    """Like :func:`run_tasks`, but ``func`` takes a batch: a list of tasks with the same ``key(task)``
    (runs that can share one :class:`~pinswarm.engine.batched.BatchedEngine`), and returns one result per
    task. Batches hold at most ``batch_size`` tasks and are spread over ``jobs`` worker processes; the
    results come back in task order. Every run is bit-identical to running it alone, so the batch
    size, ``jobs`` and ``cluster`` never change a number. On a cluster, ``jobs`` is its worker threads.
    """
    tasks = list(tasks)
    if cluster is not None:
        from pinswarm.experiments.cluster import worker_slots

        jobs = worker_slots(cluster)
    by_key: dict[Hashable, list[int]] = {}
    for i, t in enumerate(tasks):
        by_key.setdefault(key(t), []).append(i)
    # Split each family into near-equal batches, at least one per job so that every worker has work.
    batches: list[list[int]] = []
    for idxs in by_key.values():
        count = max(math.ceil(len(idxs) / batch_size), min(jobs, len(idxs)))
        size = math.ceil(len(idxs) / count)
        batches += [idxs[j : j + size] for j in range(0, len(idxs), size)]
    results: list[Any] = [None] * len(tasks)
    items = [(b, func, [tasks[i] for i in b]) for b in batches]
    with _progress(len(tasks), desc, progress) as bar:
        for idxs, res in _unordered(_call_batch, items, jobs=jobs, cluster=cluster, desc=desc):
            for i, r in zip(idxs, res, strict=True):
                results[i] = r
            bar.update(len(idxs))
    return results


def simulate_alone(task: Any, scenario_for: Callable, measure: Callable) -> Any:
    """``measure(task, scenario, result)`` of the task's scenario run alone in the in-process engine."""
    from pinswarm.engine import Engine

    scenario = scenario_for(task)
    return measure(task, scenario, Engine(scenario).run())


def simulate_in_batch(tasks: list[Any], scenario_for: Callable, measure: Callable) -> list[Any]:
    """:func:`simulate_alone` of every task, the runs stacked in one batched engine (same results)."""
    from pinswarm.engine.batched import BatchedEngine

    scenarios = [scenario_for(t) for t in tasks]
    results = BatchedEngine(scenarios).run()
    return [measure(t, sc, r) for t, sc, r in zip(tasks, scenarios, results, strict=True)]


REPLAYABLE = "_replayable"  # a row's flag (set by ``measure``): the run made no decision after tick 0


@dataclass(frozen=True)
class Study:
    """The simulation side of a study: ``scenario_for(task) -> Scenario``, ``measure(task, scenario,
    result) -> dict`` and ``batch_key(task)`` (tasks with equal keys may share one batched engine), all
    module-level functions (the worker processes import them by name); ``build_tasks(config)`` (the
    study's runs) and ``analyse(config, rows, out) -> StudyOutput`` (results, figures, report) make
    :meth:`run_study`, the study's ``run``.
    """

    name: str
    scenario_for: Callable[[Any], Any]
    measure: Callable[[Any, Any, Any], dict]
    batch_key: Callable[[Any], Hashable]
    build_tasks: Callable[[Any], Sequence[Any]] | None = None
    analyse: Callable[[Any, list[dict], str | None], StudyOutput] | None = None
    # Optional: ``replays(tasks) -> {i: j}``, the tasks whose run is task j's run whatever happens after
    # tick 0 is the same (decided before running), and ``replay_row(task_i, row_j) -> row_i``: see
    # :meth:`run`.
    replays: Callable[[list[Any]], dict[int, int]] | None = None
    replay_row: Callable[[Any, dict], dict] | None = None

    def simulate(self, task: Any) -> dict:
        """Run one task alone and measure it."""
        return simulate_alone(task, self.scenario_for, self.measure)

    def simulate_batch(self, tasks: list[Any]) -> list[dict]:
        """Run tasks that share a batch key together in a batched engine (same results as alone)."""
        return simulate_in_batch(tasks, self.scenario_for, self.measure)

    def run(
        self, tasks: Sequence[Any], *, jobs: int = 1, progress: bool = True, cluster: str | None = None
    ) -> list[dict]:
        """Every task's measures, in task order, batched and spread over ``jobs`` workers (or the Dask
        scheduler at ``cluster``).

        Replays: a task ``i`` that :attr:`replays` maps to ``j`` is not simulated when task j's run is
        replayable (its row has ``REPLAYABLE`` true: it made no decision after tick 0); its row is then
        ``replay_row(task_i, row_j)``. Otherwise it is simulated after all. ``REPLAYABLE`` is dropped
        from every row, so replays change the wall time only, never a number.
        """
        tasks = list(tasks)
        plan = self.replays(tasks) if self.replays is not None else {}
        if any(j in plan for j in plan.values()):
            raise ValueError(f"study {self.name}: a replay must refer to a task that is simulated")
        rows = self._simulate(tasks, [i for i in range(len(tasks)) if i not in plan], jobs, progress, cluster)
        again = [i for i, j in plan.items() if not rows[j].get(REPLAYABLE, False)]
        rows |= self._simulate(tasks, again, jobs, progress, cluster)
        for i, j in plan.items():
            if i not in rows:
                rows[i] = self.replay_row(tasks[i], rows[j])  # type: ignore[misc]
        for row in rows.values():
            row.pop(REPLAYABLE, None)
        return [rows[i] for i in range(len(tasks))]

    def _simulate(self, tasks: list[Any], which: list[int], jobs: int, progress: bool, cluster) -> dict:
        """``{i: row}`` of the tasks ``which``, simulated (batched, over the workers)."""
        if not which:
            return {}
        rows = run_batches(
            self.simulate_batch,
            [tasks[i] for i in which],
            key=self.batch_key,
            jobs=jobs,
            desc=self.name,
            progress=progress,
            cluster=cluster,
        )
        return dict(zip(which, rows, strict=True))

    def run_study(
        self,
        config: Any,
        *,
        jobs: int = 1,
        progress: bool = True,
        out: str | None = None,
        cluster: str | None = None,
    ) -> StudyOutput:
        """The whole study: ``analyse(config, rows, out)`` of the rows of ``build_tasks(config)``
        (``out`` only names the folder in the recorded command)."""
        if self.build_tasks is None or self.analyse is None:
            raise TypeError(f"study {self.name}: run_study needs build_tasks and analyse")
        rows = self.run(self.build_tasks(config), jobs=jobs, progress=progress, cluster=cluster)
        return self.analyse(config, rows, out)

    def bootstrap_seed(self, seed: int, *names: Any) -> int:
        """The seed of one bootstrap interval of this study: a child stream of the study seed."""
        return bootstrap_seed(self.name, seed, *names)


def bootstrap_seed(study: str, seed: int, *names: Any) -> int:
    """The seed of one bootstrap interval of ``study``: a child stream of the study seed."""
    return child_seed(int(seed), "bootstrap", study, *names)


OMIT_DEFAULT = "omit_default"


def omit_default(default: Any) -> Any:
    """A :class:`StudyConfig` field whose flag the command leaves out while it has its default value."""
    return field(default=default, metadata={OMIT_DEFAULT: True})


class StudyConfig:
    """Base of a study's frozen ``Config`` dataclass: :meth:`command` renders its fields, in declaration
    order, as the CLI flags that regenerate the numbers (``--field-name value``; ``None`` and ``False``
    left out; a field made with :func:`omit_default` left out at its default; a field with metadata
    ``flag`` and ``negate`` rendered as that bare flag when false, like ``--no-ablation``)."""

    study: ClassVar[str]

    def announce(self) -> str:
        """The run's first line: what will run (a study states its defaults in its own)."""
        return f"{self.study}: {self.runs} runs"  # type: ignore[attr-defined]

    def command(self, out: str | None = None) -> str:
        options: list[tuple[str, Any]] = []
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.metadata.get(OMIT_DEFAULT) and value == f.default:
                value = None
            if f.metadata.get("negate"):
                value = not value
            options.append((f.metadata.get("flag", "--" + f.name.replace("_", "-")), value))
        return render_command(self.study, [*options, ("--out", out)])


def render_command(study: str, options: Sequence[tuple[str, Any]]) -> str:
    """``pinswarm experiment STUDY --opt value ...`` for the options that change the numbers."""
    parts = ["pinswarm", "experiment", study]
    for flag, value in options:
        if value is None or value is False:
            continue
        parts.append(flag)
        if value is not True:
            if isinstance(value, list | tuple):
                value = ",".join(str(v) for v in value)
            parts.append(str(value))
    return shlex.join(parts)


@dataclass
class StudyOutput:
    """What a study produced: the JSON document, the figure writers, the report text."""

    results: dict
    figures: dict[str, Callable[[Path], None]] = field(default_factory=dict)  # file name -> writer(path)
    report: str = ""


def write_output(out: str | Path, output: StudyOutput, wall_time: float) -> list[Path]:
    """Write ``results.json``, the figures, ``report.md`` and ``timing.json`` into ``out``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    path = folder / "results.json"
    path.write_text(dumps_json({**output.results, "code": {"source_sha1": source_fingerprint()}}))
    written.append(path)
    for name, writer in output.figures.items():
        fig_path = folder / name
        writer(fig_path)
        written.append(fig_path)
    path = folder / "report.md"
    path.write_text(output.report)
    written.append(path)
    path = folder / "timing.json"
    path.write_text(dumps_json({"wall_time_s": round(wall_time, 3), "finished_unix": round(time.time())}))
    written.append(path)
    return written


# ------------------------------------------------------------------------------------ number formatting


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a Markdown table (``—`` for missing)."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    x = float(x)
    if x != x:
        return "—"
    if x != 0 and ((digits >= 3 and abs(x) < 10 ** -(digits - 1)) or abs(x) >= 10**6):
        return f"{x:.{max(1, digits - 1)}e}"
    return f"{x:.{digits}f}"


def fmt_ci(ci: Sequence[Any], digits: int = 4) -> str:
    return f"[{fmt(ci[0], digits)}, {fmt(ci[1], digits)}]"


def fmt_p(p: Any) -> str:
    if p is None:
        return "—"
    p = float(p)
    return f"{p:.2e}" if p < 1e-3 else f"{p:.3f}"


def section(title: str, cmd: str) -> list[str]:
    """A report section's head: its title and, right under it, the command that regenerates its numbers."""
    return [f"## {title}", "", "```sh", cmd, "```", ""]
