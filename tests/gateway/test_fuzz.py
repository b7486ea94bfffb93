"""Property-based fuzzing of the whole API from its OpenAPI schema (schemathesis) against a real gateway.

A gateway of its own (at most one live mission) with a live mission ``fuzz``; most generated cases are
pointed at that mission (and carry the admin token), so the routes are exercised past the 404. Checks:
no 5xx, documented status codes and content types, and every response body matches its schema.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis import GenerationMode
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)

from pinswarm.gateway.app import create_app
from pinswarm.gateway.auth import TokenStore
from pinswarm.gateway.missions import GatewayConfig

from .conftest import ADMIN, BOB, Gateway, start_mission

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
EXAMPLES = 30  # per operation and generation mode

# The schema is the app's own (built without starting anything); the cases go to the real server.
_app = create_app(
    GatewayConfig(router="tcp/127.0.0.1:9", data_dir=Path("/nonexistent"), tokens=TokenStore("x" * 8))
)
SCHEMA = schemathesis.openapi.from_dict(_app.openapi())
OPERATIONS = [r.ok() for r in SCHEMA.get_all_operations()]
_counter = itertools.count()


@pytest.fixture(scope="module")
def fuzz_gateway(tmp_path_factory):
    gw = Gateway(tmp_path_factory.mktemp("fuzz-gateway"), max_missions=1)
    try:
        gw.wait_ready()
        start_mission(gw, duration=600, pace="realtime", id="fuzz")
        yield gw
    finally:
        left = gw.stop()
        assert left == [], f"service processes outlived the gateway: {left}"


def _prepare(case, n: int) -> dict:
    # Most cases aim at the live mission; DELETE keeps its random ids (404) so the mission stays live.
    if "mission_id" in (case.path_parameters or {}) and n % 4 != 0 and case.method != "DELETE":
        case.path_parameters["mission_id"] = "fuzz"
    if case.path.endswith("/stream"):
        case.query = {**(case.query or {}), "limit": 1, "rate": 50}  # one state: bounded even when paused
    if n % 11 == 0:
        return {}
    return {"Authorization": f"Bearer {ADMIN if n % 5 else BOB}"}


def test_schema_covers_every_route():
    labels = {op.label for op in OPERATIONS}
    assert len(labels) >= 20 and "POST /api/v1/missions/{mission_id}/groups/{gid}/goal" in labels


CASES = [
    (op, mode)
    for op in OPERATIONS
    for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE)
    # An operation without parameters or body has nothing to make invalid.
    if mode is GenerationMode.POSITIVE or op.body or op.path_parameters or op.query
]


@pytest.mark.parametrize(("operation", "mode"), CASES, ids=[f"{op.label} {mode.value}" for op, mode in CASES])
def test_api_conforms_to_its_schema(fuzz_gateway, operation, mode):
    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=list(HealthCheck),
        phases=[Phase.explicit, Phase.generate],
    )
    def run(case):
        headers = _prepare(case, next(_counter))
        case.call_and_validate(base_url=fuzz_gateway.url, headers=headers, checks=CHECKS, timeout=15)

    run()
