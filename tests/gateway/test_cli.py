"""``pinswarm mission ...`` and ``pinswarm serve`` (run functions called directly, and the real ``pinswarm``
command in a subprocess; a real gateway)."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys

import httpx
import pytest

from pinswarm.cli import mission_cmd, serve_cmd
from pinswarm.cli.errors import UsageError

from .conftest import ADMIN, ALICE, Gateway, free_port, wait_for

SMALL_SCENARIO = """
[scenario]
name = "mine"
[agents]
count = 4
positions = [[1.0, 1.0], [2.0, 1.0], [1.0, 2.0], [2.0, 2.0]]
[world]
bounds = { xmin = 0.0, xmax = 12.0, ymin = 0.0, ymax = 6.0 }
duration = 5.0
[goal]
position = [10.0, 3.0]
"""


def mission(gateway, *argv: str, token: str = "admin-token-0001") -> int:
    parser = argparse.ArgumentParser(prog="pinswarm")
    mission_cmd.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["mission", "--url", gateway.url, "--token", token, *argv])
    return args.handler(args)


def test_mission_commands_end_to_end(gateway, capsys):
    assert (
        mission(
            gateway,
            "start",
            "paper-pin-selection",
            "--agents-per-process",
            "9",
            "--duration",
            "60",
            "--id",
            "cli",
        )
        == 0
    )
    assert capsys.readouterr().out.strip() == "cli"
    with gateway.client() as c:
        wait_for(lambda: c.state("cli"), 60, "first state of the CLI mission", interval=0.2)
    assert mission(gateway, "list") == 0
    out = capsys.readouterr().out
    assert re.match(r"ID\s+SCENARIO\s+STATUS\s+AGENTS\s+TICK\s+TIME \[s\]\s+PACE\n", out)
    assert re.search(r"^cli\s+paper-pin-selection\s+(starting|running)\s+9\s", out, re.M)
    assert mission(gateway, "list", "--json") == 0  # --json after the sub-command too
    assert "cli" in [m["id"] for m in json.loads(capsys.readouterr().out)]
    assert mission(gateway, "state", "cli") == 0
    out = capsys.readouterr().out
    assert out.startswith("mission cli")
    assert re.search(r"^GROUP\s+AGENTS\s+PIN.*\n0\s+9\s", out, re.M)
    assert mission(gateway, "metrics", "cli") == 0
    out = capsys.readouterr().out
    assert re.search(r"connectivity m_i \(eq 11\): max [\d.]+, mean [\d.]+ \(split threshold", out)
    assert re.search(r"min separation \d+\.\d{3} m", out)
    assert re.search(r"^GROUP\s+AGENTS\s+CONNECTIVITY MAX\s+TRACKING ERROR\s+PIN EFFORT\n0\s+9\s", out, re.M)
    assert mission(gateway, "metrics", "cli", "--json") == 0
    assert json.loads(capsys.readouterr().out)["mission"] == "cli"
    assert mission(gateway, "goal", "cli", "5", "1", "--group", "0") == 0
    assert re.match(r"goal \(5, 1\) m for group 0 from tick \d+", capsys.readouterr().out)
    assert mission(gateway, "--json", "goal", "cli", "6", "2") == 0
    assert '"group": null' in capsys.readouterr().out
    assert mission(gateway, "claim", "cli", "0", token=ALICE) == 0
    assert "held by alice" in capsys.readouterr().out
    assert mission(gateway, "reference", "cli", "0", "4", "1", token=ALICE) == 0
    assert mission(gateway, "release", "cli", "0", token=ALICE) == 0
    assert "handed back" in capsys.readouterr().out
    assert mission(gateway, "stop", "cli") == 0
    assert re.match(r"cli: (stopping|stopped); record in ", capsys.readouterr().out)


def test_mission_command_errors(gateway, capsys):
    """Bad input exits 2 (unknown id, wrong token, a 422 naming its fields), a failed action 1."""
    assert mission(gateway, "state", "no-such") == 2
    assert "no such mission" in capsys.readouterr().err
    assert mission(gateway, "goal", "no-such", "1", "1") == 2
    assert mission(gateway, "stop", "no-such", token="wrong-token-99") == 2
    assert "HTTP 401" in capsys.readouterr().err
    with pytest.raises(UsageError, match=r"--agents-per-process must be >= 1 \(got 0\)"):
        mission(gateway, "start", "paper-navigation", "--agents-per-process", "0")
    with pytest.raises(UsageError, match="did you mean paper-navigation"):
        mission(gateway, "start", "paper-navigaton")
    with pytest.raises(UsageError, match="--pace"):
        mission(gateway, "start", "paper-navigation", "--pace", "warp")


def test_a_422_exits_2_with_its_field_names(gateway, capsys):
    """What the gateway's validation rejects is bad input: exit 2, and the field named."""
    assert (
        mission(gateway, "start", "paper-pin-selection", "--agents-per-process", "9", "--id", "cli422") == 0
    )
    capsys.readouterr()
    try:
        assert mission(gateway, "step", "cli422", "--ticks", "200000") == 2  # above the API's limit
        err = capsys.readouterr().err
        assert "HTTP 422" in err and "invalid: ticks" in err, err
        assert mission(gateway, "goal", "cli422", "1000", "1") == 2  # outside the map
        assert "HTTP 422" in capsys.readouterr().err
        with pytest.raises(UsageError, match=r"X must be a finite number of metres \(got inf\)"):
            mission(gateway, "goal", "cli422", "inf", "1")
    finally:
        mission(gateway, "stop", "cli422")


def test_an_unreachable_gateway_is_named_with_its_url(capsys):
    port = free_port()  # nothing listens there
    parser = argparse.ArgumentParser(prog="pinswarm")
    mission_cmd.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["mission", "--url", f"http://127.0.0.1:{port}", "list"])
    assert args.handler(args) == 1
    err = capsys.readouterr().err
    assert f"cannot reach the gateway at http://127.0.0.1:{port}: connection refused" in err
    assert "HTTP 0" not in err


def test_mission_start_takes_a_scenario_file(gateway, tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text(SMALL_SCENARIO)
    assert mission(gateway, "start", str(path), "--pace", "fast", "--id", "from-file") == 0
    assert capsys.readouterr().out.strip() == "from-file"
    with gateway.client() as c:
        m = c.mission("from-file")
        assert m.scenario == "mine" and m.n_agents == 4 and m.duration == 5.0
        c.stop_mission("from-file")
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_SCENARIO.replace("count = 4", "count = 0"))
    with pytest.raises(UsageError, match="agents.count"):
        mission(gateway, "start", str(bad))
    import tomllib

    bad_json = tmp_path / "bad.json"
    bad_json.write_text(json.dumps(tomllib.loads(bad.read_text())))
    with pytest.raises(UsageError, match="agents.count: must be >= 1"):
        mission(gateway, "start", str(bad_json))


def cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", *argv], capture_output=True, text=True, timeout=60
    )


def test_the_mission_command_exit_codes_in_a_real_process(gateway):
    proc = cli("mission", "--url", gateway.url, "--token", ADMIN, "state", "no-such")
    assert proc.returncode == 2 and "no such mission" in proc.stderr
    proc = cli("mission")  # no sub-command: its help, which lists the sub-commands
    assert proc.returncode == 2
    assert "start" in proc.stderr and "metrics" in proc.stderr and "mission_command" not in proc.stderr
    proc = cli("mission", "--url", gateway.url, "lst")
    assert proc.returncode == 2 and "did you mean list?" in proc.stderr
    proc = cli("mission", "--url", gateway.url, "--token", ADMIN, "list", "--json")
    assert proc.returncode == 0 and isinstance(json.loads(proc.stdout), list)


def test_serve_generates_and_prints_an_admin_token(tmp_path):
    gw = Gateway(tmp_path, tokens=False)
    try:
        gw.wait_ready()
        text = wait_for(lambda: "#token=" in gw.log_text() and gw.log_text(), 10, "the token line")
        token = re.search(r"generated admin token .*: (\S+)", text).group(1)
        assert f"{gw.url}/#token={token}" in text  # a fragment: never in a server log
        url = f"{gw.url}/api/v1/missions/none/pause"
        assert httpx.post(url, headers={"Authorization": f"Bearer {token}"}).status_code == 404  # auth passed
        assert httpx.post(url, headers={"Authorization": "Bearer not-the-token"}).status_code == 401
    finally:
        assert gw.stop() == []


def test_serve_refuses_a_bad_tokens_file(tmp_path, capsys):
    bad = tmp_path / "tokens.json"
    bad.write_text('{"admin": "short"}')
    assert serve_cmd.main(["--tokens", str(bad), "--data-dir", str(tmp_path / "d")]) == 2
    assert "8-256 printable" in capsys.readouterr().err


def test_a_restarted_gateway_lists_the_missions_it_finds(gateway, tmp_path):
    """Records under --data-dir outlive the gateway: a new one lists them (not live) with their events."""
    wait_for(lambda: gateway.client().mission("cli").status == "stopped", 15, "the CLI mission to stop")
    gw = Gateway(tmp_path, data=gateway.data)
    try:
        gw.wait_ready()
        with gw.client() as c:
            m = c.mission("cli")
            assert m.status == "stopped" and m.scenario == "paper-pin-selection"
            assert any(e.kind == "group_created" for e in c.events("cli").events)
            r = httpx.get(f"{gw.url}/api/v1/missions/cli/state")
            assert r.status_code == 503 and "ended before this gateway started" in r.json()["detail"]
            with pytest.raises(Exception) as exc:
                c.start_mission("paper-navigation", id="cli")
            assert getattr(exc.value, "status", None) == 409
    finally:
        assert gw.stop() == []
