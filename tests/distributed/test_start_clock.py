"""up's start-up figures: the first tick apart from the steady rate (pinswarm.cli.up_cmd.StartClock)."""

from __future__ import annotations

from pinswarm.cli import up_cmd


def test_first_tick_and_steady_rate_are_apart(monkeypatch):
    now = [10.0]
    monkeypatch.setattr(up_cmd.time, "perf_counter", lambda: now[0])
    clock = up_cmd.StartClock(started=10.0, dt=0.02)
    now[0] = 11.5
    clock.services_up()
    assert clock.up == 1.5 and clock.line() is None
    now[0] = 12.0
    assert not clock.tick(0)  # no tick yet
    assert clock.tick(3) and clock.first == 2.0  # the first progress seen: 3 ticks done at 2 s
    now[0] = 14.0
    assert not clock.tick(103)  # 100 more ticks in 2 s: 50 ticks/s, 1.00x real time at dt = 0.02
    assert clock.line() == "first tick after 2.00 s; steady 50 ticks/s (1.00x real time) over 100 ticks"
