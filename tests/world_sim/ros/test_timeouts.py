"""world_sim.ros.timeouts: discovery and dead_after scale with N and the epochs measured unless given."""

import math

import pytest
from hypothesis import given, strategies as st

from world_sim.ros.timeouts import AUTO, DiscoveryWatch, auto_dead_after, check_timeout, discovery_patience


def test_patience_is_a_minute_at_least_and_a_tenth_of_a_second_per_sensor():
    assert discovery_patience(150) == 60.0
    assert discovery_patience(1000) == 100.0
    assert discovery_patience(10_000) == 1000.0


def test_dead_after_is_ten_seconds_at_least_a_hundredth_per_sensor_and_three_median_epochs():
    assert auto_dead_after(150) == 10.0
    assert auto_dead_after(5000) == 50.0  # before any epoch closed
    assert auto_dead_after(150, [0.02, 0.03, 0.5]) == 10.0
    assert auto_dead_after(5000, [20.6, 19.0, 22.0, 300.0]) == pytest.approx(3 * 21.3)  # the median, not the outlier
    assert auto_dead_after(1000, [4.0]) == 12.0


@given(st.integers(1, 100_000), st.lists(st.floats(0, 1e4), max_size=30))
def test_dead_after_never_falls_below_the_fixed_default_and_grows_with_the_epochs(n, walls):
    d = auto_dead_after(n, walls)
    assert d >= 10.0 and d >= n / 100
    assert auto_dead_after(n, [w * 2 for w in walls]) >= d


def test_an_auto_discovery_waits_while_sensors_keep_appearing():
    w = DiscoveryWatch(150, AUTO, start=0.0)
    assert w.auto and w.limit == 60.0
    for t in range(0, 600, 30):  # a new sensor every 30 s: ten minutes, and still patient
        assert not w.expired(t // 30, now=float(t))
    assert not w.expired(19, now=630.0)
    assert w.expired(19, now=570.0 + 60.5)  # 60 s and more since the last one
    assert w.describe() == "none new for 60 s"


def test_a_given_discovery_timeout_is_a_deadline_from_the_start_and_zero_waits_forever():
    w = DiscoveryWatch(150, 5.0, start=100.0)
    assert not w.expired(1, now=104.0)
    assert w.expired(2, now=105.5)  # progress does not extend a deadline
    forever = DiscoveryWatch(150, 0.0, start=0.0)
    assert not forever.expired(0, now=1e9)


@pytest.mark.parametrize("value", [-2.0, -0.5, math.nan])
def test_a_timeout_below_zero_but_auto_is_one_line(value):
    with pytest.raises(ValueError, match=r"^discovery_timeout: must be >= 0 \(0 = never\) or -1 \(auto\), got "):
        DiscoveryWatch(10, value, start=0.0)
    with pytest.raises(ValueError, match=r"^dead_after: must be >= 0 \(0 = never\) or -1 \(auto\), got "):
        check_timeout("dead_after", value)
