"""``pinswarm mission ...`` and ``pinswarm serve`` (run functions called directly; a real gateway)."""

from __future__ import annotations

import argparse
import re

import httpx
import pytest

from pinswarm.cli import mission_cmd, serve_cmd
from pinswarm.cli.errors import UsageError

from .conftest import ALICE, Gateway, wait_for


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
    assert re.search(r"^cli\s+paper-pin-selection\s+(starting|running)", capsys.readouterr().out, re.M)
    assert mission(gateway, "state", "cli") == 0
    out = capsys.readouterr().out
    assert out.startswith("mission cli") and "group 0: 9 agents" in out
    assert mission(gateway, "goal", "cli", "5", "1", "--group", "0") == 0
    assert re.match(r"goal \(5, 1\) for group 0 from tick \d+", capsys.readouterr().out)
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
    assert mission(gateway, "state", "no-such") == 1
    assert "no such mission" in capsys.readouterr().err
    assert mission(gateway, "goal", "no-such", "1", "1") == 1
    assert mission(gateway, "stop", "no-such", token="wrong-token-99") == 1
    assert "HTTP 401" in capsys.readouterr().err
    with pytest.raises(UsageError):
        mission(gateway, "start", "paper-navigation", "--agents-per-process", "0")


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
