"""The four studies on tiny runs: result keys, same starts, same seed same numbers (any --jobs)."""

import numpy as np
import pytest

from pinswarm.experiments import delay, fragmentation, navigation, pin_selection
from pinswarm.experiments.common import iteration_seed
from pinswarm.record import dumps_json
from pinswarm.scenario import load_scenario

TINY = pin_selection.Config(runs=2, seed=3, duration=1.0, sensitivity_runs=1)


@pytest.fixture(scope="module")
def pin_out():
    return pin_selection.run(TINY, jobs=1, progress=False)


def test_pin_selection_keys(pin_out):
    res = pin_out.results
    assert res["lead_reading"] == "pinned" and set(res["readings"]) == {"pinned", "minimal"}
    for reading, methods in (("pinned", ("gramian", "random", "degree")), ("minimal", ("gramian", "random"))):
        r = res["readings"][reading]
        assert tuple(r["protocol"]["methods"]) == methods
        for method in methods:
            for meas in ("rms_error", "pin_effort", "distance_travelled"):
                d = r["methods"][method][meas]
                assert set(d) >= {"mean", "median", "ci95", "per_run"}
                assert len(d["per_run"]) == TINY.runs and len(d["ci95"]) == 2
                assert all(v > 0 for v in d["per_run"])
        for meas in ("rms_error", "pin_effort", "distance_travelled"):
            c = r["paired"][meas]
            assert {"p_value", "q_value", "verdict", "win_rate", "wins", "ties", "losses"} <= set(c)
            assert c["against"] == "random"
        assert set(r["ordering"]) == {"per_measure", "same_direction", "holds"}
    assert res["readings"]["pinned"]["protocol"]["minimal_group"] is False
    assert res["readings"]["minimal"]["protocol"]["minimal_group"] is True
    assert res["paper"]["rms_error"] == {"random": 0.6771, "gramian": 0.6632}
    assert res["readings"]["pinned"]["protocol"]["acceptance_radius"] == 0.5
    names = [v["name"] for v in res["sensitivity"]["variants"]]
    assert any(n.startswith("T=") for n in names) and any(n.startswith("region=") for n in names)
    params = {v["parameter"] for v in res["sensitivity"]["variants"]}
    assert {"waypoint_advance", "reference_speed", "acceptance_radius"} <= params
    for reading in ("pinned", "minimal"):
        assert {
            f"{reading}_fig6_tracking_error.png",
            f"{reading}_fig7_pin_effort.png",
            f"{reading}_fig8_distance_travelled.png",
        } <= set(pin_out.figures)
    assert TINY.command() in pin_out.report
    assert "ordering" in pin_out.report


def test_pin_selection_same_start_per_iteration():
    s = iteration_seed(TINY.seed, "pin-selection", 1)
    starts = [
        load_scenario("paper-pin-selection", overrides={"seed": s, "control.pin_selection": m}).initial_q
        for m in ("gramian", "random", "degree")
    ]
    assert all(np.array_equal(starts[0], q) for q in starts[1:])
    other = load_scenario(
        "paper-pin-selection", overrides={"seed": iteration_seed(TINY.seed, "pin-selection", 0)}
    )
    assert not np.array_equal(starts[0], other.initial_q)  # a new start every iteration


def test_pin_selection_is_deterministic_across_jobs(pin_out):
    again = pin_selection.run(TINY, jobs=2, progress=False)
    assert dumps_json(again.results) == dumps_json(pin_out.results)
    assert again.report == pin_out.report


def test_pin_selection_seed_changes_numbers(pin_out):
    other = pin_selection.run(
        pin_selection.Config(runs=2, seed=4, duration=1.0, sensitivity_runs=0), jobs=1, progress=False
    )
    assert (
        other.results["readings"]["pinned"]["methods"]["gramian"]["rms_error"]["per_run"]
        != pin_out.results["readings"]["pinned"]["methods"]["gramian"]["rms_error"]["per_run"]
    )


def test_navigation_tiny(tmp_path):
    out = navigation.run(navigation.Config(runs=2, duration=2.0), jobs=1, progress=False)
    res = out.results
    assert res["config"]["seed"] == load_scenario("paper-navigation").seed
    assert {"splits", "split_events", "arrival_time", "max_groups"} <= set(res["run0"])
    assert (res["run0"]["start"], res["run0"]["model"], res["run0"]["seed"]) == ("lattice", "paper", 1)
    assert set(res["summary"]) == {"lattice", "random-connected"}
    for by_model in res["summary"].values():
        assert set(by_model) == {"paper", "safe"}
        for s in by_model.values():
            assert s["runs"] == 2 and sum(s["splits_histogram"].values()) == 2
            assert set(s["runs_with_paper_splits"]) == {"k", "n", "rate", "ci95"}
    assert len(res["runs"]) == 8
    assert set(res["paper_splits"]) == {"paper", "safe"}
    assert set(out.figures) == {
        "fig3_snapshots.png",
        "fig4_connectivity_metric.png",
        "fig5_minimal_group.png",
    }
    for name, writer in out.figures.items():
        writer(tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_navigation_random_start_differs_from_the_lattice():
    lattice = navigation.scenario_for(
        navigation.Task("paper-navigation", 0, 1, 2.0, False, "lattice", "paper")
    )
    rand = navigation.scenario_for(
        navigation.Task("paper-navigation", 0, 1, 2.0, False, "random-connected", "safe")
    )
    assert lattice.start == "lattice" and rand.start == "random-connected"
    assert rand.params.model == "safe" and lattice.params.model == "paper"
    assert lattice.initial_q.shape == rand.initial_q.shape
    assert not np.array_equal(lattice.initial_q, rand.initial_q)
    assert np.array_equal(lattice.initial_q, load_scenario("paper-navigation").initial_q)


def test_fragmentation_tiny():
    cfg = fragmentation.Config(runs=1, seed=2, duration=2.0)
    out = fragmentation.run(cfg, jobs=1, progress=False)
    res = out.results
    for m in ("proposed", "plain", "informed"):
        assert {"stranded_any", "arrived", "penetrated"} <= set(res[m]["rates"])
        assert set(res[m]["rates"]["stranded_any"]) == {"k", "n", "rate", "ci95"}
        assert {"components_max", "arrival_time", "obstacle_penetrations", "operators_used"} <= set(
            res[m]["measures"]
        )
    assert {"difference", "ci95", "mcnemar_p"} <= set(res["paired"]["proposed_vs_plain"]["stranded_any"])
    assert res["protocol"]["methods"]["plain"] == {
        "label": fragmentation.LABELS["plain"],
        "split": False,
        "informed": False,
    }
    assert res["protocol"]["methods"]["informed"]["informed"] is True
    assert res["runs"][0]["plain"]["informed_agents"] == 1
    assert res["runs"][0]["informed"]["informed_agents"] == 10
    assert res["verdict"]["active_splitting_reduces_stranded_runs"]
    assert fragmentation.random_field(2, 0) == fragmentation.random_field(2, 0)


def test_delay_mechanisms_agree():
    base = load_scenario("paper-pin-selection")
    for c in (0, 1, 5, 20):
        by_replace = base.replace(delay_ticks=c)
        by_key = load_scenario("paper-pin-selection", overrides={"world.comm_delay": c * base.dt})
        assert by_replace.delay_ticks == by_key.delay_ticks == c


def test_delay_tiny():
    cfg = delay.Config(runs=1, seed=0, delays=(0, 2), duration=1.0)
    out = delay.run(cfg, jobs=1, progress=False)
    res = out.results
    assert set(res["summary"]) == {"cohesion", "no_cohesion"}
    for c in res["summary"]:
        assert set(res["summary"][c]) == {"0", "2"}
        assert {"rms_error", "spread_mean", "vn_error_mean", "always_connected"} <= set(
            res["summary"][c]["0"]
        )
    # c = 0 uses the exact centre (eq 13): the agents' estimates have no error.
    assert res["summary"]["cohesion"]["0"]["vn_error_mean"]["mean"] == pytest.approx(0.0, abs=1e-12)
    assert res["summary"]["cohesion"]["2"]["vn_error_mean"]["mean"] > 0
    assert [r["delay_ticks"] for r in res["runs"]] == [0, 2, 0, 2]


def test_verdict_reads_direction_and_corrected_significance():
    def c(diff, q, wins=3, losses=1):
        return {"mean_difference": diff, "q_value": q, "wins": wins, "losses": losses}

    assert pin_selection.verdict(c(-0.1, 0.01)) == "holds"
    assert pin_selection.verdict(c(-0.1, 0.2)) == "same direction, not significant"
    assert pin_selection.verdict(c(0.1, 0.2)) == "opposite"
    assert pin_selection.verdict(c(0.1, 0.01)) == "opposite, significant"
    assert pin_selection.verdict(c(0.0, 1.0, 0, 0)) == "no difference"
    o = pin_selection.ordering(
        {
            "a": {**c(-1, 0.01), "verdict": "holds"},
            "b": {**c(-1, 0.3), "verdict": "same direction, not significant"},
        }
    )
    assert o["same_direction"] and not o["holds"]
