"""Every write route: no token, a wrong token, and someone else's group (or an operator on an admin route)."""

from __future__ import annotations

import httpx
import pytest

from .conftest import ADMIN, ALICE, BOB

ADMIN_ROUTES = [
    ("POST", "/missions", {"scenario": "paper-navigation"}),
    ("DELETE", "/missions/main", None),
    ("POST", "/missions/main/pause", None),
    ("POST", "/missions/main/resume", None),
    ("POST", "/missions/main/step", {"ticks": 1}),
    ("POST", "/missions/main/pace", {"pace": "realtime"}),
    ("POST", "/missions/main/goal", {"x": 5, "y": 12}),
]
GROUP_ROUTES = [
    ("POST", "/missions/main/groups/0/goal", {"x": 5, "y": 12}),
    ("POST", "/missions/main/groups/0/claim", None),
    ("POST", "/missions/main/groups/0/release", None),
    ("POST", "/missions/main/groups/0/reference", {"x": 6, "y": 10}),
    ("POST", "/missions/main/groups/0/waypoints", {"waypoints": [{"x": 6, "y": 10}]}),
]
WRITES = ADMIN_ROUTES + GROUP_ROUTES
ids = [f"{m} {p}" for m, p, _ in WRITES]


@pytest.fixture(scope="module")
def held(gateway, mission):
    """alice holds group 0 of the main mission for this module."""
    with gateway.client(ALICE) as alice, gateway.client(ADMIN) as admin:
        alice.claim("main", 0)
        before = {
            k: len(admin.events("main", kind=k).events) for k in ("goal", "pause", "claim", "release", "step")
        }
        yield before
        if any(c.group == 0 for c in admin.claims("main").claims):
            admin.release("main", 0)


def call(gateway, method, path, body, headers):
    return httpx.request(method, f"{gateway.url}/api/v1{path}", json=body, headers=headers, timeout=10)


@pytest.mark.parametrize(("method", "path", "body"), WRITES, ids=ids)
@pytest.mark.parametrize(
    "headers",
    [
        {},
        {"Authorization": "Bearer wrong-token-123"},
        {"Authorization": f"Basic {ADMIN}"},
        {"Authorization": ""},
    ],
    ids=["none", "wrong", "basic", "empty"],
)
def test_write_without_a_valid_token_is_401(gateway, held, method, path, body, headers):
    r = call(gateway, method, path, body, headers)
    assert r.status_code == 401, r.text
    assert r.headers.get("www-authenticate") == "Bearer" and r.json()["detail"]


@pytest.mark.parametrize(
    ("method", "path", "body"), ADMIN_ROUTES, ids=[f"{m} {p}" for m, p, _ in ADMIN_ROUTES]
)
@pytest.mark.parametrize("token", [ALICE, BOB], ids=["alice", "bob"])
def test_operator_token_on_an_admin_route_is_403(gateway, held, method, path, body, token):
    r = call(gateway, method, path, body, {"Authorization": f"Bearer {token}"})
    assert r.status_code == 403, r.text
    assert "admin" in r.json()["detail"]


@pytest.mark.parametrize(
    ("method", "path", "body"), GROUP_ROUTES, ids=[f"{m} {p}" for m, p, _ in GROUP_ROUTES]
)
def test_someone_elses_group_is_403(gateway, held, method, path, body):
    r = call(gateway, method, path, body, {"Authorization": f"Bearer {BOB}"})
    assert r.status_code == 403, r.text
    assert "alice" in r.json()["detail"] or "not yours" in r.json()["detail"]


def test_admin_cannot_steer_a_held_group_but_may_release_it(gateway, held):
    h = {"Authorization": f"Bearer {ADMIN}"}
    r = call(gateway, "POST", "/missions/main/groups/0/reference", {"x": 6, "y": 10}, h)
    assert r.status_code == 403
    r = call(gateway, "POST", "/missions/main/groups/0/claim", None, h)
    assert r.status_code == 403


def test_refused_writes_changed_nothing(gateway, held, admin):
    assert [(c.group, c.claimant) for c in admin.claims("main").claims] == [(0, "alice")]
    info = admin.mission("main")
    assert info.status == "running" and not info.paused
    for kind, nxt in held.items():
        assert len(admin.events("main", kind=kind).events) == nxt, kind
    assert [m.id for m in admin.missions()].count("main") == 1


def test_holder_may_set_its_groups_goal_and_admin_may_release(gateway, held, admin):
    r = call(
        gateway,
        "POST",
        "/missions/main/groups/0/goal",
        {"x": 5, "y": 12},
        {"Authorization": f"Bearer {ALICE}"},
    )
    assert r.status_code == 202, r.text
    r = call(gateway, "POST", "/missions/main/groups/0/release", None, {"Authorization": f"Bearer {ADMIN}"})
    assert r.status_code == 200 and r.json()["claimant"] == "alice"
    assert admin.claims("main").claims == []


@pytest.mark.parametrize("path", ["/missions", "/missions/main", "/missions/main/state", "/scenarios"])
def test_reads_need_no_token(gateway, mission, path):
    assert httpx.get(f"{gateway.url}/api/v1{path}", timeout=10).status_code == 200
