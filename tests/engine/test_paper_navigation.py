"""End to end: `pinswarm simulate paper-navigation` in a real process, checked against §4.1 and eq 17."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pinswarm.model import (
    alpha_pairs,
    alpha_repulsion_pairs,
    beta_agents_for_params,
    beta_pairs,
    gamma_term,
    sum_by_owner,
)
from pinswarm.planning import drive
from pinswarm.record import load_run
from pinswarm.scenario import parse_scenario


def simulate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", "simulate", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope="module")
def nav_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("nav")
    proc = simulate("paper-navigation", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    arrays, doc = load_run(out)
    return out, arrays, doc


def test_splits_at_least_once(nav_run):
    _, arrays, doc = nav_run
    assert doc["summary"]["splits"] >= 1
    assert any(e["kind"] == "split" for e in doc["events"])


def test_groups_never_outnumber_operators_nor_fall_below_n_min(nav_run):
    _, arrays, doc = nav_run
    operators = doc["scenario"]["control"]["operators"]
    n_min = len(arrays["q"][0]) // operators
    for row in arrays["group"]:
        ids, counts = np.unique(row[row >= 0], return_counts=True)
        assert len(ids) <= operators
        assert counts.min() >= n_min


def test_no_agent_enters_an_obstacle(nav_run):
    _, arrays, doc = nav_run
    sc = parse_scenario(doc["scenario"])
    q = arrays["q"]
    clearance = sc.obstacles.clearance(q.reshape(-1, 2))
    assert clearance.min() > 0.0


def test_every_agent_ends_within_the_arrival_radius_of_the_goal(nav_run):
    _, _, doc = nav_run
    s = doc["summary"]
    assert s["arrival_radius"] == pytest.approx(max(2.0, 0.6 * 10**0.5 + 0.5))
    assert max(s["final_distance_to_goal"]) <= s["arrival_radius"]
    assert s["final_groups"] == 1 and s["merges"] >= 1  # the split groups met again and merged


def test_one_pin_per_group_and_minimal_flag_consistent(nav_run):
    _, arrays, doc = nav_run
    n_min = len(arrays["q"][0]) // doc["scenario"]["control"]["operators"]
    for k in range(0, len(arrays["t"]), 25):
        group, pin, minimal = arrays["group"][k], arrays["pin"][k], arrays["minimal"][k]
        for gid in np.unique(group[group >= 0]):
            members = group == gid
            assert pin[members].sum() == 1
            assert (minimal[members] == (members.sum() < 2 * n_min)).all()


def _broken_edges_in_force(events, tick):
    """Edges broken by the splits up to ``tick``, less those a merge up to ``tick`` restored."""
    broken = set()
    for e in events:
        if e["tick"] > tick:
            continue
        if e["kind"] == "split":
            broken |= {tuple(sorted(pair)) for pair in e["broken_edges"]}
        elif e["kind"] == "merge":
            inside = set(e["members"])
            broken = {pair for pair in broken if not (pair[0] in inside and pair[1] in inside)}
    return broken


def _out_of_sight(a, b, circles) -> bool:
    """The segment a-b passes closer than its radius to a circle's centre (written out here, apart from
    pinswarm.geometry.sight_blocked)."""
    d = b - a
    for c in circles:
        t = min(max(float(np.dot(np.asarray(c.center) - a, d) / np.dot(d, d)), 0.0), 1.0)
        if np.linalg.norm(a + t * d - np.asarray(c.center)) < c.radius:
            return True
    return False


def test_recorded_u_nominal_is_exactly_eq_17_for_agents_without_delayed_terms(nav_run):
    """Recompute eq 17 independently (brute-force neighbours, β-agents, γ) for non-minimal agents.

    Under the safe default a broken edge, and a pair out of sight, keeps only the repulsive part of its
    α term (docs/choices.md).
    """
    _, arrays, doc = nav_run
    sc = parse_scenario(doc["scenario"])
    params = sc.params
    assert params.model == "safe"
    q, p, u = arrays["q"], arrays["p"], arrays["u_nominal"]
    n = q.shape[1]
    waypoints = {tuple(np.round(w, 12)) for e in doc["events"] if e["kind"] == "plan" for w in e["waypoints"]}
    checked = 0
    for k in range(0, len(arrays["t"]), 7):
        broken = _broken_edges_in_force(doc["events"], k)
        qk, pk = q[k], p[k]
        rows = [i for i in range(n) if arrays["group"][k, i] >= 0 and not arrays["minimal"][k, i]]
        for i in rows:
            # a pair out of sight (a circle on the line between them) is cut like a broken edge
            close = [j for j in range(n) if j != i and np.linalg.norm(qk[j] - qk[i]) < params.r]
            hidden = {j for j in close if _out_of_sight(qk[i], qk[j], sc.obstacles.circles)}
            nbrs = [j for j in close if tuple(sorted((i, j))) not in broken and j not in hidden]
            ua = alpha_pairs(qk[nbrs] - qk[i], pk[nbrs] - pk[i], params).sum(axis=0) if nbrs else np.zeros(2)
            cut = [j for j in close if tuple(sorted((i, j))) in broken or j in hidden]
            if cut:
                ua = ua + alpha_repulsion_pairs(qk[cut] - qk[i], params).sum(axis=0)
            ba = beta_agents_for_params(qk[i : i + 1], pk[i : i + 1], sc.obstacles, params)
            ub = sum_by_owner(beta_pairs(ba.q_hat - qk[i], ba.p_hat - pk[i], params), ba.agent, 1)[0]
            ug = np.zeros(2)
            ref = arrays["q_ref"][k, i]
            assert np.isfinite(ref).all() or not arrays["pin"][k, i]
            if np.isfinite(ref).all():
                # p_ref: 0 for a plan's waypoint and for a member gathered onto the goal or led back to
                # its group (Reference.rejoin); the pin's velocity as its operator saw it on the tick
                # before under the centre drive (pinswarm.planning.drive)
                plain = tuple(np.round(ref, 12)) in waypoints or not arrays["pin"][k, i]
                p_ref = np.zeros(2) if plain else p[max(k - 1, 0), i]
                ug = gamma_term(qk[i : i + 1], pk[i : i + 1], ref[None], p_ref[None], params)[0]
            np.testing.assert_allclose(u[k, i], ua + ub + ug, rtol=0, atol=1e-9)
            checked += 1
    assert checked > 1000


def test_applied_u_is_the_filtered_nominal_input(nav_run):
    # Where the filter left an agent alone, u is u_nominal bit for bit; everywhere |u| <= u_max.
    _, arrays, doc = nav_run
    params = parse_scenario(doc["scenario"]).params
    u, nominal, mode = arrays["u"], arrays["u_nominal"], arrays["safety"]
    assert np.array_equal(u[mode == 0], nominal[mode == 0])
    assert (mode == 2).any()  # the barrier did bind somewhere in this run
    assert np.linalg.norm(u, axis=2).max() <= params.u_max * (1 + 1e-12)
    assert not np.array_equal(u[mode == 2], nominal[mode == 2])


def test_references_are_waypoints_of_the_logged_plans_or_the_centre_drive(nav_run):
    # A minimal group's reference is a waypoint of a logged plan. A non-minimal group's pin is served the
    # centre drive's reference (pinswarm.planning.drive): its own position, observed on the tick before,
    # plus F / c1 with |F| <= F_SHARE * u_max.
    _, arrays, doc = nav_run
    params = parse_scenario(doc["scenario"]).params
    waypoints = {tuple(np.round(w, 12)) for e in doc["events"] if e["kind"] == "plan" for w in e["waypoints"]}
    rows, agents = np.nonzero(np.isfinite(arrays["q_ref"][..., 0]))
    assert len(rows) > 0
    driven = 0
    for k, i in zip(rows[::50], agents[::50], strict=True):
        ref = arrays["q_ref"][k, i]
        if tuple(np.round(ref, 12)) in waypoints:
            # a minimal group's waypoint, served on the assignment in force at k - 1 or at k, or the goal
            # for a member the gathering leads onto it
            assert arrays["minimal"][max(k - 1, 0) : k + 1, i].any() or not arrays["pin"][k, i]
            continue
        offset = np.hypot(*(ref - arrays["q"][max(k - 1, 0), i]))
        assert offset <= drive.F_SHARE * params.u_max / params.c1_gamma + 1e-9
        driven += 1
    assert driven > 0


def test_same_seed_same_files_byte_for_byte(nav_run, tmp_path):
    out_a, _, _ = nav_run
    proc = simulate("paper-navigation", "--out", str(tmp_path), "--quiet")
    assert proc.returncode == 0, proc.stderr
    for name in ("run.npz", "run.json"):
        assert (out_a / name).read_bytes() == (tmp_path / name).read_bytes(), name


def test_run_json_holds_resolved_scenario_events_and_summary(nav_run):
    _, _, doc = nav_run
    assert doc["scenario"]["seed"] == 1
    assert doc["scenario"]["params"]["c1_alpha"] == 2.0
    assert len(doc["scenario"]["agents"]["positions"]) == 10
    kinds = {e["kind"] for e in doc["events"]}
    assert {"group_created", "plan", "split", "pin_change"} <= kinds
    for key in (
        "splits",
        "max_groups",
        "min_group_size",
        "min_obstacle_clearance",
        "final_distance_to_goal",
        "arrival_time",
    ):
        assert key in doc["summary"]
    assert doc["extra_terms"] == []
    json.dumps(doc)
