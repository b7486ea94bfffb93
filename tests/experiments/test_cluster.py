"""``pinswarm experiment ... --cluster ADDRESS`` on a real Dask ``LocalCluster`` (processes, 127.0.0.1).

Results are byte-identical to ``--jobs 1``; a worker killed (by PID) while it runs a task of the study
leaves a study that completes with the same bytes; a bad or unreachable address exits 2 naming the flag.
"""

import os
import signal
import threading
import time

import pytest

from pinswarm.cli.main import main

distributed = pytest.importorskip("distributed")

NAV = ["navigation", "--runs", "3", "--duration", "4", "--quiet"]
PIN = ["pin-selection", "--runs", "3", "--duration", "2", "--sensitivity-runs", "0", "--quiet"]


@pytest.fixture(scope="module")
def cluster():
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(k, "1")  # inherited by the worker processes, as the local pool does
    lc = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    try:
        yield lc
    finally:
        lc.close(timeout=30)


def _study(argv, out, *extra):
    """results.json and report.md of a study written to ``out`` (the same folder for the runs compared:
    the command recorded names it)."""
    assert main(["experiment", *argv, "--out", str(out), *extra]) == 0
    return (out / "results.json").read_bytes(), (out / "report.md").read_bytes()


@pytest.mark.parametrize("argv", [NAV, PIN], ids=["navigation-tasks", "pin-selection-batches"])
def test_cluster_results_equal_jobs_1(argv, cluster, tmp_path):
    alone = _study(argv, tmp_path / "out", "--jobs", "1")
    on_cluster = _study(argv, tmp_path / "out", "--cluster", cluster.scheduler_address)
    assert on_cluster == alone


def test_worker_killed_mid_study_still_same_results(cluster, tmp_path):
    alone = _study(NAV, tmp_path / "out", "--jobs", "1")
    client = distributed.Client(cluster.scheduler_address, set_as_default=False)
    outcome: dict = {}

    def study():
        try:
            outcome["bytes"] = _study(NAV, tmp_path / "out", "--cluster", cluster.scheduler_address)
        except BaseException as exc:  # reported by the assert below
            outcome["error"] = exc

    runner = threading.Thread(target=study, daemon=True)
    runner.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and runner.is_alive() and time.monotonic() < deadline:
        busy = [w for w, keys in client.processing().items() if any("pinswarm-navigation" in k for k in keys)]
        if busy:
            pids = client.run(os.getpid, workers=[busy[0]])
            killed = pids[busy[0]]
            os.kill(killed, signal.SIGKILL)  # the nanny starts a fresh worker; the scheduler re-runs the task
        time.sleep(0.05)
    runner.join(timeout=240)
    client.close()
    assert killed is not None, "no worker was seen running a task of the study"
    assert not runner.is_alive(), "the study did not finish after a worker was killed"
    assert "error" not in outcome, outcome.get("error")
    assert outcome["bytes"] == alone


@pytest.mark.parametrize("address", ["not an address", "tcp://127.0.0.1:99999", "tcp://127.0.0.1:9"])
def test_bad_or_unreachable_cluster_exits_2(address, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["experiment", *NAV, "--cluster", address, "--out", str(out)]))
    assert exc.value.code == 2
    assert "--cluster" in capsys.readouterr().err
    assert not out.exists()
