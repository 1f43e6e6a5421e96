"""The speed probe: a positive figure that grows with the work it does, and one-line errors."""

import pytest

from swarmnav.bench import probe
from swarmnav.bench.probe import probe_ms


def test_the_probe_is_cpu_milliseconds_of_its_fixed_job():
    first, second = probe_ms(), probe_ms(repeat=1)
    assert first > 0 and second > 0
    assert first == round(first, 2)


def test_the_probe_grows_with_its_job(monkeypatch):
    base = probe_ms(repeat=3)
    monkeypatch.setattr(probe, "PROBE_CALLS", probe.PROBE_CALLS * 8)
    # Eight times the calls: at least twice the CPU time, however the machine's speed moves between them.
    assert probe_ms(repeat=3) > 2 * base


@pytest.mark.parametrize("repeat", [0, -1, 1.5, True, "3"])
def test_a_bad_repeat_is_one_line_naming_it(repeat):
    with pytest.raises(ValueError, match=rf"^repeat: must be an integer >= 1, got {repeat!r}$".replace("(", r"\(")):
        probe_ms(repeat=repeat)
