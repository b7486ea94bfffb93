"""Pure parts of the web surface: Host parsing and the allow-list, the bounded mission history."""

from __future__ import annotations

import numpy as np
import pytest

from pinswarm.gateway.history import MissionHistory, Sample, frame_answer, series_answer
from pinswarm.gateway.web_security import allowed_hosts, check_host_name, host_name


@pytest.mark.parametrize(
    ("header", "name"),
    [
        ("localhost:8000", "localhost"),
        ("LocalHost", "localhost"),
        ("127.0.0.1:1", "127.0.0.1"),
        ("[::1]:8000", "::1"),
        ("[::1]", "::1"),
        ("example.org.", "example.org"),
        ("", ""),
    ],
)
def test_host_name_drops_port_brackets_and_case(header, name):
    assert host_name(header) == name


def test_allowed_hosts_adds_the_bound_address_but_not_a_wildcard():
    assert allowed_hosts("127.0.0.1") == {"localhost", "127.0.0.1", "::1"}
    assert "192.168.1.20" in allowed_hosts("192.168.1.20")
    assert allowed_hosts("0.0.0.0") == allowed_hosts("::") == {"localhost", "127.0.0.1", "::1"}
    assert "fe80::1" in allowed_hosts("fe80::1")
    assert {"mybox.lan", "*"} <= allowed_hosts("0.0.0.0", ["MyBox.lan:80", "*"])


@pytest.mark.parametrize("bad", ["a b", "http://x", "x/y", "-", "", "a..b", "x" * 300])
def test_check_host_name_refuses_what_is_not_a_host(bad):
    with pytest.raises(ValueError, match="--allowed-host"):
        check_host_name(bad)


@pytest.mark.parametrize("good", ["mybox.lan", "192.168.1.20", "::1", "[::1]", "*", "host-1"])
def test_check_host_name_accepts_names_and_addresses(good):
    assert check_host_name(good) == good


def sample(tick: int, n: int = 3) -> Sample:
    q = np.full((n, 2), float(tick), dtype=np.float32)
    return Sample(
        tick=tick,
        time=tick * 0.02,
        values={
            "connectivity_max": 0.1,
            "tracking_error": None,
            "min_separation": 1.0,
            "min_clearance": 0.5,
            "tick_rate": 50.0,
            "group_count": 1.0,
        },
        q=q,
        group=np.zeros(n, np.int32),
        pin=np.array([True] + [False] * (n - 1)),
        failed=np.zeros(n, bool),
    )


def test_history_stays_bounded_and_evenly_spaced_from_the_first_tick():
    h = MissionHistory(3, max_samples=16)
    kept = sum(h.add(sample(t)) for t in range(10_000))
    assert len(h.samples) <= 16 and kept > 16
    ticks = [s.tick for s in h.samples]
    assert ticks[0] == 0 and ticks == sorted(ticks)
    gaps = np.diff(ticks)
    assert gaps.max() <= 2 * gaps.min()  # even spacing within a factor of the last doubling
    assert h.stride >= 10_000 // 16  # the stride grew with the mission
    assert not h.add(sample(ticks[-1] + 1))  # within the stride: not kept


def test_history_is_capped_by_positions_for_big_swarms():
    assert MissionHistory(100_000).max_samples == 20  # 4 M positions / (2 x 100 000)
    assert MissionHistory(10).max_samples == 1500


def test_frames_and_series_answer_what_was_recorded():
    h = MissionHistory(3)
    for t in range(0, 1000, 5):
        h.add(sample(t))
    f = frame_answer("m", h, 503, trail_s=1.0, dt=0.02)
    assert f.tick == 500 and f.q[0] == [500.0, 500.0] and f.pin == [True, False, False]
    assert f.trail_ticks == list(range(450, 500, 5))  # the second before, oldest first
    assert len(frame_answer("m", h, 999, trail_s=600, dt=0.02).trail) <= 60
    assert frame_answer("m", h, 0, trail_s=5, dt=0.02).trail == []
    assert frame_answer("m", MissionHistory(3), 10, 5, 0.02) is None
    s = series_answer("m", h, since=900, threshold=0.4, d_safe=0.3, r_prime=0.78)
    assert s.tick == list(range(900, 1000, 5)) and s.tracking_error == [None] * 20
    assert s.connectivity_threshold == 0.4 and len(s.min_separation) == 20
