"""A paced run that falls behind says so (pinswarm.services.pacing.PaceWatch): wall-clock only."""

from __future__ import annotations

from pinswarm.services.pacing import BEHIND_AFTER, PaceWatch


def test_behind_real_time_after_a_second_late_and_back_when_caught_up():
    watch = PaceWatch(dt=0.02)
    assert watch.observe(0, 0.0, 0.0, 1.0) is None
    assert watch.observe(50, 1.0, 0.5, 1.0) is None  # late, but within the second
    assert watch.observe(100, 2.5, BEHIND_AFTER + 0.2, 1.0) == "behind"
    assert watch.observe(120, 3.0, 1.5, 1.0) is None  # still behind: the spell grows
    assert watch.observe(150, 3.5, 0.1, 1.0) == "caught_up"
    summary = watch.summary()
    assert summary["behind_real_time"] is True
    assert summary["behind_spells"] == [{"from_tick": 100, "to_tick": 150, "max_lag_s": 1.5}]
    # 150 ticks of 0.02 s in 3.5 s of wall time
    assert summary["achieved_real_time_factor"] == round(150 * 0.02 / 3.5, 4)
    assert summary["asked_real_time_factor"] == 1.0


def test_a_run_on_pace_is_never_flagged():
    watch = PaceWatch(dt=0.02)
    for k in range(200):
        assert watch.observe(k, k * 0.02, 0.003, 1.0) is None
    assert watch.summary()["behind_real_time"] is False
    assert abs(watch.summary()["achieved_real_time_factor"] - 1.0) < 1e-9
