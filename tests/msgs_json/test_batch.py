"""msgs_json.batch: the world's batches to and from its radio relays, and the relay's rule of when to send."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msgs_json import MessageError
from msgs_json.batch import (DETECT, MAX_BATCH_BYTES, RX, STATUS, TX, TxBatcher, batches, pack_batch, parse_status,
                             relay_shares, status_record, unpack_batch)

records = st.lists(st.tuples(st.integers(0, 2**32 - 1), st.sampled_from([RX, DETECT, TX, STATUS]),
                             st.binary(max_size=300)), max_size=40)


@given(records)
@settings(max_examples=200, deadline=None)
def test_a_batch_unpacks_to_its_records_in_order(recs):
    assert unpack_batch(pack_batch(recs)) == recs


@given(records, st.integers(1, 2000))
@settings(max_examples=200, deadline=None)
def test_batches_keep_every_record_in_order_and_cut_only_past_the_limit(recs, limit):
    out = batches(recs, limit)
    assert [r for b in out for r in unpack_batch(b)] == recs
    for b in out[:-1]:  # every batch but the last reached the limit with its last record
        body = len(b) - 16
        last = unpack_batch(b)[-1]
        assert body >= limit > body - 9 - len(last[2])


@pytest.mark.ros
def test_a_batch_is_a_serialized_uint8_multiarray():
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import UInt8MultiArray

    raw = pack_batch([(7, TX, b"abc")])
    msg = deserialize_message(raw, UInt8MultiArray)
    assert bytes(msg.data) == raw[16:] and len(msg.layout.dim) == 0
    # and what rclpy serializes, padded or not, unpacks
    from rclpy.serialization import serialize_message

    assert unpack_batch(serialize_message(msg)) == [(7, TX, b"abc")]


@pytest.mark.parametrize("raw, message", [
    (b"", "batch: not a serialized std_msgs/UInt8MultiArray with an empty layout (bad header)"),
    (b"\x00\x01\x00\x00" + b"\x01" + b"\x00" * 11, "batch: not a serialized std_msgs/UInt8MultiArray with an empty "
                                                    "layout (bad header)"),
    (pack_batch([(1, RX, b"abc")])[:-1], "batch: data length 12 does not match the message's 11 bytes"),
    (pack_batch([(1, RX, b"abc")]) + b"\x00" * 4, "batch: data length 12 does not match the message's 16 bytes"),
    (pack_batch([])[:12] + (5).to_bytes(4, "little") + b"\x00" * 5, "batch: record at byte 0 is cut short"),
    (pack_batch([(1, 9, b"")]), "batch: record at byte 0 has kind 9, expected 0..3"),
    (pack_batch([(1, RX, b"ab"), (2, TX, b"")])[:12] + (20).to_bytes(4, "little")
     + pack_batch([(1, RX, b"ab")])[16:] + (2).to_bytes(4, "little") + b"\x02" + (99).to_bytes(4, "little"),
     "batch: record at byte 11 says 99 bytes, 0 are left"),
])
def test_a_malformed_batch_is_one_line_naming_what_is_wrong(raw, message):
    with pytest.raises(MessageError) as exc:
        unpack_batch(raw)
    assert str(exc.value) == message


def test_a_status_says_which_ids_are_subscribed_and_which_are_hosted_twice():
    shard, kind, payload = status_record(3, subscribed="0-9,12", twice="4")
    assert (shard, kind) == (3, STATUS)
    assert parse_status(payload) == ("0-9,12", "4")


@pytest.mark.parametrize("payload, message", [
    (b"{", "batch: status is not JSON"),
    (b"[]", "batch: status: expected an object with the strings 'subscribed' and 'twice'"),
    (b'{"subscribed": "0-3"}', "batch: status: expected an object with the strings 'subscribed' and 'twice'"),
])
def test_a_bad_status_is_one_line(payload, message):
    with pytest.raises(MessageError) as exc:
        parse_status(payload)
    assert str(exc.value) == message


@given(st.integers(1, 3000), st.integers(1, 40))
def test_relay_shares_cover_the_ids_in_contiguous_nearly_equal_shares(n, relays):
    shares = relay_shares(n, relays)
    assert [i for s in shares for i in s] == list(range(n))
    assert len(shares) == min(n, relays)
    assert max(map(len, shares)) - min(map(len, shares)) <= 1


@pytest.mark.parametrize("n, relays, message", [
    (0, 2, "n: must be an integer >= 1, got 0"),
    (10, 0, "relays: must be an integer >= 1, got 0"),
    (10, True, "relays: must be an integer >= 1, got True"),
])
def test_relay_shares_refuses_bad_counts(n, relays, message):
    with pytest.raises(ValueError) as exc:
        relay_shares(n, relays)
    assert str(exc.value) == message


def test_the_batcher_sends_a_full_share_at_once_and_a_partial_one_after_its_delay():
    b = TxBatcher(3, 0.002)
    assert not b.due(0.0) and b.flush() is None
    assert not b.take(0, b"a", 1.0)
    assert not b.due(1.001) and b.due(1.002)  # the delay counts from the first held tx
    assert not b.take(1, b"b", 1.0015)
    assert b.take(2, b"c", 1.0016)  # the relay's whole share
    assert unpack_batch(b.flush()) == [(0, TX, b"a"), (1, TX, b"b"), (2, TX, b"c")]
    assert b.held == 0 and not b.due(5.0) and b.flush() is None


def test_the_batcher_sends_before_a_batch_grows_past_its_size():
    b = TxBatcher(10_000, 1.0)
    big = b"x" * 1000
    sent = [b.take(i, big, 0.0) for i in range(60)]
    first = sent.index(True)
    assert (first + 1) * (1000 + 9) >= MAX_BATCH_BYTES > first * (1000 + 9)


@pytest.mark.parametrize("size, delay, message", [
    (0, 0.1, "size: must be an integer >= 1, got 0"),
    (3, 0.0, "delay: must be > 0, got 0.0"),
])
def test_the_batcher_refuses_bad_settings(size, delay, message):
    with pytest.raises(ValueError) as exc:
        TxBatcher(size, delay)
    assert str(exc.value) == message
