"""Run ids and mission ids are command-line values of every service: none may start with '-'."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from pinswarm.gateway.models import MissionCreate
from pinswarm.protocol import check_run_id

from .helpers import cli

BAD = ["-x", "--help", "-", ".hidden", "_x", "a" * 65, "a/b", ""]
GOOD = ["a", "m-1", "run_2.b", "7" * 64]


@pytest.mark.parametrize("run_id", BAD)
def test_bad_run_ids_are_refused(run_id):
    with pytest.raises(ValueError, match="run id"):
        check_run_id(run_id)
    with pytest.raises(ValidationError) as exc:
        MissionCreate(scenario="paper-navigation", id=run_id)
    assert exc.value.errors()[0]["loc"] == ("id",)


@pytest.mark.parametrize("run_id", GOOD)
def test_good_run_ids_pass(run_id):
    assert check_run_id(run_id) == run_id
    assert MissionCreate(scenario="paper-navigation", id=run_id).id == run_id


@pytest.mark.parametrize("arg", ["--run-id=-x", "--run-id=--help"])
def test_up_refuses_a_dash_run_id_before_starting(tmp_path, arg):
    proc = cli("up", "paper-navigation", "--out", str(tmp_path / "up"), arg, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "--run-id" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "up").exists()
