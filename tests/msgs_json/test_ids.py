"""The id-set text form: a round trip, folded runs, and one-line errors."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from msgs_json.ids import format_ids, parse_ids


def test_ranges_and_singles():
    assert parse_ids("0-3,7,9-10") == [0, 1, 2, 3, 7, 9, 10]
    assert parse_ids(" 4 , 6-6,") == [4, 6]
    assert format_ids([10, 0, 1, 2, 3, 7, 9]) == "0-3,7,9-10"
    assert format_ids([5]) == "5"
    assert format_ids([]) == ""


@given(st.sets(st.integers(0, 5000), min_size=1, max_size=200))
def test_format_then_parse_gives_the_sorted_ids(ids):
    text = format_ids(ids)
    assert parse_ids(text) == sorted(ids)
    # Runs are folded: as many parts as maximal runs of consecutive ids.
    runs = sum(1 for i in ids if i - 1 not in ids)
    assert len(text.split(",")) == runs


@pytest.mark.parametrize("text, message", [
    ("5-2", r"^ids: bad range '5-2' in '5-2'$"),
    ("-1", r"^ids: expected e.g. 0-74,80, got '-1'$"),
    ("0-x", r"^ids: expected e.g. 0-74,80, got '0-x'$"),
    ("a", r"^ids: expected e.g. 0-74,80, got 'a'$"),
    (" , ", r"^ids: no sensor ids in ' , '$"),
])
def test_bad_text_is_one_line_naming_it(text, message):
    with pytest.raises(ValueError, match=message):
        parse_ids(text)
