"""A 40 000-level dotted key (80 KiB) through the gateway's parse and create routes: 422 naming the
limit, before any parse, and the gateway's memory stays where it was (issue 31: 39 KiB took it from 170
MB to 2 235 MB and it kept 1 961 MB after the 422)."""

from __future__ import annotations

import json

import httpx
import pytest

from pinswarm.scenario.loader import _bundled_dir
from pinswarm.scenario.mapping import MAX_DEPTH
from pinswarm.scenario.text_limits import MAX_KEY_CHARS

from .conftest import ADMIN, Gateway

LEVELS = 40_000
PEAK_MB = 300
KEPT_MB = 20
HEADERS = {"Authorization": f"Bearer {ADMIN}"}


def _memory_mb(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of ``pid`` in MB: resident now, and the peak over the process's life."""
    fields = {}
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            name, _, value = line.partition(":")
            if name in ("VmRSS", "VmHWM"):
                fields[name] = int(value.split()[0]) / 1024
    return fields["VmRSS"], fields["VmHWM"]


@pytest.fixture(scope="module")
def plain_gateway(tmp_path_factory):
    """A gateway of its own, with no mission: its memory is the parse's alone."""
    gw = Gateway(tmp_path_factory.mktemp("nesting"))
    try:
        gw.wait_ready()
        yield gw
    finally:
        assert gw.stop() == []


def _deep_key() -> str:
    return ".".join(["a"] * LEVELS) + " = 1\n"


def test_deep_text_and_bodies_get_422_naming_the_limit_and_memory_stays(plain_gateway):
    gw = plain_gateway
    url = f"{gw.url}/api/v1"
    base = _bundled_dir().joinpath("paper-navigation.toml").read_text()
    with httpx.Client(timeout=60, headers=HEADERS) as c:
        assert c.post(f"{url}/scenarios/parse", json={"text": base}).status_code == 200  # warm: imports
        before, _ = _memory_mb(gw.proc.pid)
        cases = [
            ("/scenarios/parse", {"text": base + _deep_key()}, "a dotted key nested deeper"),
            ("/scenarios/parse", {"text": _deep_key() * 12}, "a dotted key nested deeper"),  # ~1 MB
            ("/scenarios/parse", {"text": json.dumps({"x": 1}) + "[" * LEVELS, "format": "json"}, "nested"),
            ("/missions", {"scenario": {"a": {"a." * LEVELS + "a": 1}}}, f"longer than {MAX_KEY_CHARS}"),
            ("/missions", {"scenario": "paper-navigation", "overrides": {"a." * LEVELS + "a": 1}}, "longer"),
        ]
        for path, body, words in cases:
            r = c.post(f"{url}{path}", json=body)
            assert r.status_code == 422, (path, r.status_code, r.text[:300])
            detail = r.json()["detail"]
            assert words in detail and "the limit" in detail, (path, detail[:300])
        # A body nested 40 000 levels deep (JSON) never reaches FastAPI's parser.
        deep_body = '{"scenario": ' + '{"a": ' * LEVELS + "1" + "}" * LEVELS + "}"
        r = c.post(f"{url}/missions", content=deep_body, headers={"Content-Type": "application/json"})
        assert r.status_code == 422 and f"a scenario may nest {MAX_DEPTH} levels" in r.json()["detail"], (
            r.text
        )
        after, peak = _memory_mb(gw.proc.pid)
        assert c.get(f"{gw.url}/healthz").status_code == 200
    print(f"gateway RSS before {before:.0f} MB, after {after:.0f} MB, peak {peak:.0f} MB")
    assert after - before < KEPT_MB, (before, after)
    assert peak < PEAK_MB, peak


def test_a_scenario_within_the_limits_still_parses_and_starts_nothing(plain_gateway):
    text = _bundled_dir().joinpath("paper-pin-selection.toml").read_text()
    r = httpx.post(
        f"{plain_gateway.url}/api/v1/scenarios/parse", json={"text": text}, headers=HEADERS, timeout=30
    )
    assert r.status_code == 200 and r.json()["name"] == "paper-pin-selection", r.text
