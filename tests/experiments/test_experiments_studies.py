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
    for method in ("gramian", "random", "degree"):
        for meas in ("rms_error", "pin_effort", "distance_travelled"):
            d = res[method][meas]
            assert set(d) >= {"mean", "median", "ci95", "per_run"}
            assert len(d["per_run"]) == TINY.runs and len(d["ci95"]) == 2
            assert all(v > 0 for v in d["per_run"])
    for meas in ("rms_error", "pin_effort", "distance_travelled"):
        assert {"p_value", "win_rate", "wins", "ties", "losses"} <= set(res["paired"][meas])
        assert res["paired"][meas]["against"] == "random"
    assert res["paper"]["rms_error"] == {"random": 0.6771, "gramian": 0.6632}
    assert set(res["ordering"]) == {"per_measure", "holds", "holds_significantly"}
    assert res["protocol"]["acceptance_radius"] == 0.5 and res["protocol"]["gramian_horizon_T"]
    names = [v["name"] for v in res["sensitivity"]["variants"]]
    assert any(n.startswith("T=") for n in names) and any(n.startswith("region=") for n in names)
    assert {"fig6_tracking_error.png", "fig7_pin_effort.png", "fig8_distance_travelled.png"} <= set(
        pin_out.figures
    )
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
        other.results["gramian"]["rms_error"]["per_run"] != pin_out.results["gramian"]["rms_error"]["per_run"]
    )


def test_navigation_tiny(tmp_path):
    out = navigation.run(navigation.Config(runs=1, duration=2.0), jobs=1, progress=False)
    res = out.results
    assert res["config"]["seed"] == load_scenario("paper-navigation").seed
    assert {"splits", "split_events", "arrival_time", "max_groups"} <= set(res["run0"])
    assert set(out.figures) == {
        "fig3_snapshots.png",
        "fig4_connectivity_metric.png",
        "fig5_minimal_group.png",
    }
    for name, writer in out.figures.items():
        writer(tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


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


def test_ordering_reads_direction_and_significance():
    def c(diff, lo, hi, p):
        return {"mean_difference": diff, "ci95_difference": [lo, hi], "p_value": p}

    o = pin_selection.ordering(
        {
            "rms_error": c(0.001, 0.0005, 0.002, 0.001),
            "pin_effort": c(-0.01, -0.02, -0.005, 0.001),
            "distance_travelled": c(-0.01, -0.03, 0.01, 0.2),
        }
    )
    assert o["per_measure"]["rms_error"] == {
        "direction": "above",
        "gramian_below_random": False,
        "significant": True,
    }
    assert (
        o["per_measure"]["pin_effort"]["significant"]
        and not o["per_measure"]["distance_travelled"]["significant"]
    )
    assert not o["holds"] and not o["holds_significantly"]
    o = pin_selection.ordering({"a": c(-1, -2, -0.5, 0.01), "b": c(-1, -2, 0.5, 0.3)})
    assert o["holds"] and not o["holds_significantly"]
