"""The two readings of §4.2: the `pinned` reading's mechanics against hand-computed values, and the
report saying exactly what results.json records (verdicts from the FDR-adjusted p-values)."""

import re

import numpy as np
import pytest
from scipy.stats import false_discovery_control

from pinswarm.engine import Engine
from pinswarm.experiments import pin_selection
from pinswarm.experiments.common import fmt, fmt_ci, fmt_p
from pinswarm.params import Params
from pinswarm.scenario import ScenarioError, parse_scenario

# Six agents on a line at the lattice distance d = 1 m, at rest: every α term is exactly φ(0) = 0 (the
# neighbours at 2 m are beyond r = 1.3 m), so at tick 0 an agent's input is its γ and cohesion terms.
CHAIN = [[float(x), 0.0] for x in range(6)]
CENTROID = np.array([2.5, 0.0])
# The first waypoint is 0.45 m from the centroid (within the 0.5 m acceptance radius) and >= 0.67 m from
# every agent; the second is farther from every agent than the first.
PATH = [[2.5, 0.45], [2.5, 5.0], [2.5, 10.0]]


def chain(operators: int, advance: str, speed: float = 0.0, comm_delay: float = 0.02, velocity=(0.0, 0.0)):
    return parse_scenario(
        {
            "seed": 0,
            "agents": {"count": 6, "positions": CHAIN, "velocity": list(velocity)},
            "world": {
                "bounds": {"xmin": -5, "xmax": 15, "ymin": -5, "ymax": 15},
                "duration": 0.06,
                "comm_delay": comm_delay,
            },
            "control": {
                "operators": operators,
                "split": False,
                "pin_selection": "degree",
                "waypoint_advance": advance,
                "reference_speed": speed,
            },
            "params": {"model": "paper"},
            "waypoints": {"path": PATH},
        }
    )


def first_tick(scenario):
    a = Engine(scenario).run().arrays
    pin = int(np.flatnonzero(a["pin"][0])[0])
    return a, pin


def test_pinned_gamma_acts_on_the_pins_own_state_and_no_cohesion_term():
    sc = chain(operators=3, advance="centroid")
    assert sc.n_min == 2 and sc.n_agents >= 2 * sc.n_min  # the group is not minimal
    a, pin = first_tick(sc)
    assert not a["minimal"][0].any()
    g = Params()
    q_ref = a["q_ref"][0, pin]
    # Eq 16, second case: c1γ (q_goal − q_pin) + c2γ (p_goal − p_pin), with p = 0 and p_goal = 0.
    np.testing.assert_allclose(a["u"][0, pin], g.c1_gamma * (q_ref - np.array(CHAIN[pin])), atol=1e-12)
    others = np.delete(a["u"][0], pin, axis=0)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)  # no cohesion pull towards the centre (2.5, 0)


def test_pinned_gamma_damps_the_pins_own_velocity():
    v = np.array([0.3, -0.2])  # every agent alike: the velocity-consensus terms vanish
    a, pin = first_tick(chain(operators=3, advance="centroid", velocity=v))
    g = Params()
    q_ref = a["q_ref"][0, pin]
    # Eq 16, second case, with p_goal = 0: c1γ (q_goal − q_pin) + c2γ (0 − p_pin), p_pin = v.
    expected = g.c1_gamma * (q_ref - np.array(CHAIN[pin])) - g.c2_gamma * v
    np.testing.assert_allclose(a["u"][0, pin], expected, atol=1e-12)
    np.testing.assert_allclose(np.delete(a["u"][0], pin, axis=0), 0.0, atol=1e-12)  # no cohesion term


def test_minimal_reading_steers_the_centre_and_pulls_every_agent_to_it():
    a, pin = first_tick(chain(operators=1, advance="pin", comm_delay=0.0))  # the exact centre (eq 13)
    assert a["minimal"][0].all()
    g = Params()
    q_ref = a["q_ref"][0, pin]
    # Agent 0 is no pin: its input is the cohesion term c1vn (centre − q_0) (the exact centre at tick 0).
    np.testing.assert_allclose(a["u"][0, 0], g.c1_vn * (CENTROID - np.array(CHAIN[0])), atol=1e-12)
    expected_pin = g.c1_gamma * (q_ref - CENTROID) + g.c1_vn * (CENTROID - np.array(CHAIN[pin]))
    np.testing.assert_allclose(a["u"][0, pin], expected_pin, atol=1e-12)


def test_waypoint_advances_on_the_centroid_or_on_the_pin():
    a, pin = first_tick(chain(operators=3, advance="centroid"))
    np.testing.assert_array_equal(a["q_ref"][0, pin], PATH[1])  # the centroid is within 0.5 m of PATH[0]
    a, pin = first_tick(chain(operators=3, advance="pin"))
    assert np.linalg.norm(np.array(PATH[0]) - CHAIN[pin]) > 0.5
    np.testing.assert_array_equal(a["q_ref"][0, pin], PATH[0])  # the pin has not reached it


def test_reference_speed_is_the_path_velocity():
    a, pin = first_tick(chain(operators=3, advance="centroid", speed=0.8))
    g = Params()
    # Index 1: the leg PATH[0] -> PATH[1] points along +y, so p_goal = (0, 0.8).
    expected = g.c1_gamma * (np.array(PATH[1]) - CHAIN[pin]) + g.c2_gamma * np.array([0.0, 0.8])
    np.testing.assert_allclose(a["u"][0, pin], expected, atol=1e-12)


def test_waypoint_advance_option_is_validated():
    with pytest.raises(ScenarioError, match="control.waypoint_advance"):
        chain(operators=3, advance="progress")  # explicit waypoints are not a planned path
    with pytest.raises(ScenarioError, match="control.waypoint_advance"):
        chain(operators=3, advance="sideways")
    with pytest.raises(ScenarioError, match="control.reference_speed"):
        chain(operators=3, advance="pin", speed=-1.0)


def test_study_readings_are_the_documented_scenarios():
    seed = 123
    pinned = pin_selection.scenario_for(
        pin_selection.Task("paper-pin-selection", "main", 0, seed, "gramian", reading="pinned")
    )
    minimal = pin_selection.scenario_for(
        pin_selection.Task("paper-pin-selection", "main", 0, seed, "gramian", reading="minimal")
    )
    assert (pinned.operators, pinned.n_min, pinned.split, pinned.waypoint_rule) == (3, 3, False, "centroid")
    assert pinned.n_agents >= 2 * pinned.n_min and pinned.params.model == "paper"
    assert (minimal.operators, minimal.n_min, minimal.waypoint_rule) == (1, 9, "pin")
    np.testing.assert_array_equal(pinned.initial_q, minimal.initial_q)  # the same start


# ------------------------------------------------------------------------------- report == results


@pytest.fixture(scope="module")
def tiny():
    cfg = pin_selection.Config(runs=5, seed=1, duration=3.0, sensitivity_runs=3)
    return cfg, pin_selection.run(cfg, jobs=1, progress=False)


def _split(line: str) -> list[str]:
    """The cells of a Markdown table row (an escaped ``\\|`` stays inside its cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]


def _cells(report: str, section: str, first_cell: str) -> list[str]:
    part = report[report.index(section) :]
    return _split(next(ln for ln in part.splitlines() if ln.startswith(f"| {first_cell} |")))


def test_q_values_are_the_bh_adjustment_of_every_comparison(tiny):
    _, out = tiny
    res = out.results
    comps = [res["readings"][r]["paired"][m] for r in pin_selection.READINGS for m in pin_selection.MEASURES]
    comps += [v["measures"][m] for v in res["sensitivity"]["variants"] for m in pin_selection.MEASURES]
    assert res["fdr"]["tests"] == len(comps)
    want = false_discovery_control([c["p_value"] for c in comps], method="bh")
    np.testing.assert_allclose([c["q_value"] for c in comps], want)
    for c in comps:
        lower = c["mean_difference"] < 0
        if c["verdict"] == "holds":
            assert lower and c["q_value"] < 0.05
        elif c["verdict"] == "same direction, not significant":
            assert lower and c["q_value"] >= 0.05
        elif c["verdict"].startswith("opposite"):
            assert c["mean_difference"] > 0
        else:
            assert c["verdict"] == "no difference" and c["wins"] == c["losses"] == 0


def test_report_table2_equals_results(tiny):
    _, out = tiny
    res = out.results
    for reading in pin_selection.READINGS:
        r = res["readings"][reading]
        for meas in pin_selection.MEASURES:
            cells = _cells(out.report, f"## Reading `{reading}`", pin_selection.MEASURE_LABEL[meas])
            c = r["paired"][meas]
            m = r["methods"]
            assert cells[3] == f"{fmt(m['random'][meas]['mean'])} {fmt_ci(m['random'][meas]['ci95'])}"
            assert cells[4] == f"{fmt(m['gramian'][meas]['mean'])} {fmt_ci(m['gramian'][meas]['ci95'])}"
            assert cells[-5] == f"{fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])}"
            assert cells[-4] == fmt_p(c["p_value"]) and cells[-3] == fmt_p(c["q_value"])
            assert cells[-2] == f"{c['wins']} / {c['ties']} / {c['losses']}"
            assert cells[-1] == c["verdict"]
            label = pin_selection.MEASURE_LABEL[meas]
            assert f"- {label}: **{c['verdict']}**" in out.report


def test_report_sensitivity_rows_and_run_counts_equal_results(tiny):
    cfg, out = tiny
    sens = out.results["sensitivity"]
    assert sens["runs"] == cfg.sensitivity_runs == out.results["config"]["sensitivity_runs"]
    section = out.report[out.report.index("## Sensitivity") :]
    assert f"## Sensitivity ({sens['runs']} iterations per variant" in section
    rows = [ln for ln in section.splitlines() if ln.startswith("| ") and not ln.startswith("| variant")]
    rows = [ln for ln in rows if not ln.startswith("| protocol")]
    assert len(rows) == len(sens["variants"])
    for line, v in zip(rows, sens["variants"], strict=True):
        cells = _split(line)
        assert cells[1] == v["reading"] and int(cells[2]) == v["runs"]
        for j, meas in enumerate(pin_selection.MEASURES):
            c = v["measures"][meas]
            assert c["n"] == v["runs"]
            assert cells[3 + j] == (
                f"{fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])}, q = {fmt_p(c['q_value'])}, "
                f"{c['verdict']}"
            )
    assert out.report.count(out.results["command"]) == 1  # the command is stated once
