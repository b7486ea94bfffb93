"""`pinswarm up --foxglove-port 0 --mcap`: the recorder serves Foxglove live (no run.rrd without --rerun),
and the distributed run's MCAP carries the same messages, byte for byte, as `simulate --mcap`."""

import json

from .helpers import cli, free_port, kill_leftovers


def _messages(path):
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        return [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]


def test_up_serves_foxglove_and_its_mcap_equals_simulates(tmp_path):
    args = ("paper-navigation", "--duration", "4")
    sim, up = tmp_path / "sim", tmp_path / "up"
    proc = cli("simulate", *args, "--out", str(sim), "--quiet", "--mcap", str(tmp_path / "sim.mcap"))
    assert proc.returncode == 0, proc.stderr
    proc = cli(
        "up", *args, "--out", str(up), "--foxglove-port", "0", "--mcap", str(tmp_path / "up.mcap"),
        "--agents-per-process", "5", "--port", str(free_port()),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    info = json.loads((up / ".pinswarm" / "foxglove.json").read_text())
    assert info["url"] == f"ws://127.0.0.1:{info['port']}" and info["port"] > 0
    assert f"live Foxglove server on {info['url']}" in proc.stderr
    assert {"topic": "/swarm/agents", "type": "geometry_msgs/msg/PoseArray"} in info["channels"]
    assert not (up / "run.rrd").exists()  # the recorder logs a rerun timeline only with --rerun
    assert _messages(tmp_path / "up.mcap") == _messages(tmp_path / "sim.mcap")
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []
    assert cli("up", *args, "--foxglove-port", "70000").returncode == 2
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        proc = cli(
            "up", *args, "--foxglove-port", str(busy.getsockname()[1]), "--out", str(tmp_path / "busy")
        )
        assert proc.returncode == 2 and "--foxglove-port" in proc.stderr and "in use" in proc.stderr
