"""Running a study's tasks on a Dask distributed scheduler (``pinswarm experiment ... --cluster ADDRESS``).

The same task items as the local ``spawn`` pool (:mod:`pinswarm.experiments.common`) are submitted to the
scheduler, one future per item, and yielded as they complete. Every run draws only from its own seed
(:func:`pinswarm.experiments.common.iteration_seed`), so where a run executes never changes a number: the
results are byte-identical to ``--jobs`` on one machine.

Worker loss: the scheduler re-runs the tasks of a worker that disappears (up to its
``distributed.scheduler.allowed-failures``); a task that still ends in ``KilledWorker`` (or is cancelled
with its worker) is submitted again here, up to :data:`RESUBMITS` times, with a line on stderr. A task
that raises (a :class:`~pinswarm.experiments.common.TaskError`) is not retried: runs are deterministic,
it would fail again.

``dask.distributed`` is imported only here, and only when a cluster is asked for.
"""

from __future__ import annotations

import re
import sys
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = ["RESUBMITS", "ClusterError", "check_address", "connect", "map_unordered", "worker_slots"]

RESUBMITS = 3  # extra submissions of a task whose workers kept dying
CONNECT_TIMEOUT_S = 10.0

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s/:]+(:\d{1,5})?$|^[^\s/:]+:\d{1,5}$")
_clients: dict[str, Any] = {}


class ClusterError(RuntimeError):
    """The scheduler cannot be reached, has no workers, or its workers run other code."""


def check_address(address: str) -> str:
    """``tcp://HOST:PORT`` (or ``HOST:PORT``, taken as tcp); a :class:`ValueError` names what is wrong."""
    text = str(address).strip()
    if not _ADDRESS.match(text):
        raise ValueError(f"must be a scheduler address like tcp://HOST:8786, got {address!r}")
    port = text.rsplit(":", 1)[1] if text.count(":") >= 1 and text.rsplit(":", 1)[1].isdigit() else None
    if port is not None and not 0 < int(port) < 65536:
        raise ValueError(f"port must be 1..65535, got {port}")
    return text if "://" in text else f"tcp://{text}"


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT_S) -> Any:
    """A (cached) ``distributed.Client`` on ``address`` with at least one worker running this code.

    Raises :class:`ClusterError` when the scheduler does not answer within ``timeout`` seconds, has no
    worker, or a worker's ``pinswarm`` core differs from this one (its numbers would differ).
    """
    address = check_address(address)
    client = _clients.get(address)
    if client is not None and client.status == "running":
        return client
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - distributed is a dependency
        raise ClusterError(f"--cluster needs dask.distributed: {exc}") from exc
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"no Dask scheduler answers at {address} within {timeout:g} s ({exc})") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError):
        client.close()
        raise ClusterError(f"the Dask scheduler at {address} has no worker after {timeout:g} s") from None
    _check_code(client, address)
    _clients[address] = client
    return client


def _worker_fingerprint() -> str:
    from pinswarm.experiments.code_version import source_fingerprint

    return source_fingerprint()


def _check_code(client: Any, address: str) -> None:
    from pinswarm.experiments.code_version import source_fingerprint

    mine = source_fingerprint()
    try:
        theirs = client.run(_worker_fingerprint)
    except Exception as exc:  # a worker without pinswarm installed
        client.close()
        raise ClusterError(
            f"the workers of {address} cannot run pinswarm: {type(exc).__name__}: {exc}"
        ) from None
    other = sorted(w for w, fp in theirs.items() if fp != mine)
    if other:
        client.close()
        raise ClusterError(
            f"workers {', '.join(other)} of {address} run other pinswarm code (core {theirs[other[0]]}, "
            f"here {mine}); their numbers would differ"
        )


def worker_slots(address: str) -> int:
    """Task slots (worker threads) of the cluster: how many batches to cut so every worker has work."""
    client = connect(address)
    return max(1, sum(client.nthreads().values()))


def map_unordered(
    call: Callable[[Any], Any], items: Sequence[Any], address: str, *, desc: str = "runs"
) -> Iterator[Any]:
    """``call(item)`` of every item on the cluster, yielded as they complete (any order).

    A task lost with its workers is submitted again (at most :data:`RESUBMITS` times); an exception the
    task raised is re-raised here.
    """
    from concurrent.futures import CancelledError

    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    client = connect(address)
    tag = uuid.uuid4().hex[:8]
    outstanding: dict[str, tuple[Any, int, int]] = {}  # key -> (future, item index, submission number)

    def submit(i: int, attempt: int):
        fut = client.submit(
            call, items[i], key=f"pinswarm-{desc.replace(' ', '-')}-{tag}-{i}-{attempt}", pure=False
        )
        outstanding[fut.key] = (fut, i, attempt)
        return fut

    pending = as_completed([submit(i, 0) for i in range(len(items))], loop=client.loop)
    try:
        for fut in pending:
            _, i, attempt = outstanding.pop(fut.key)
            try:
                result = fut.result()
            except (KilledWorker, CancelledError) as exc:
                if attempt >= RESUBMITS:
                    raise ClusterError(
                        f"task {i} of {desc} was lost with its workers {attempt + 1} times: {exc}"
                    ) from None
                print(
                    f"pinswarm: task {i} of {desc} lost with its worker ({type(exc).__name__}); "
                    f"submitting it again ({attempt + 1}/{RESUBMITS})",
                    file=sys.stderr,
                )
                pending.add(submit(i, attempt + 1))
                continue
            fut.release()
            yield result
    finally:  # a failed task or an abandoned generator: nothing of ours is left running
        if outstanding:
            client.cancel([f for f, _, _ in outstanding.values()])
