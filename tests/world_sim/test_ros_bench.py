"""world_sim.ros_bench: argument checks (the measurement itself runs minutes; see docs for its numbers)."""

import pytest

from world_sim.ros_bench import measure_ros_epoch


@pytest.mark.parametrize("kw, match", [
    ({"auth": "maybe"}, r"auth: must be 'on', 'off' or 'both', got 'maybe'"),
    ({"floor": "fast"}, r"floor: must be 'string', 'serialized' or 'both', got 'fast'"),
    ({"repeat": 0}, r"n_sensors, epochs, processes, repeat: must be >= 1"),
])
def test_bad_arguments_are_one_line_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        measure_ros_epoch(10, 5, 1, **kw)
