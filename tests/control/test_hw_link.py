"""The workstation link: wire format, ordering, staleness, loss and clock jumps."""

from __future__ import annotations

import struct
import zlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fabkit.control.hw.link import (
    FLAG_FRESH,
    KIND_COMMAND,
    KIND_HEARTBEAT,
    LINK_VERSION,
    MAX_AGE_S,
    REBASE_COUNT,
    SEQ_MOD,
    LinkReceiver,
    LinkSender,
    MalformedMessageError,
    Message,
    decode_message,
    encode_message,
    seq_newer,
)
from fabkit.errors import ValidationError

S = 1_000_000_000  # ns per s


def msg(seq, t_s, values=(1.0, 2.0), version=LINK_VERSION) -> bytes:
    return encode_message(Message(KIND_COMMAND, seq, int(t_s * S), values, FLAG_FRESH, version))


def receiver() -> LinkReceiver:
    return LinkReceiver(open_socket=False)


@given(
    st.integers(0, SEQ_MOD - 1),
    st.integers(0, 2**63),
    st.lists(st.floats(-1e6, 1e6, width=32), max_size=24),
    st.integers(0, 0xFFFF),
)
def test_messages_round_trip(seq, stamp, values, flags):
    m = Message(KIND_COMMAND, seq, stamp, tuple(values), flags)
    assert decode_message(encode_message(m)) == m


def test_the_wire_layout_is_the_documented_one():
    data = msg(7, 1.5, (500.0,))
    assert data[:4] == b"FK\x01\x01"
    assert struct.unpack("!I", data[4:8]) == (7,)
    assert struct.unpack("!Q", data[8:16]) == (int(1.5 * S),)
    assert struct.unpack("!f", data[20:24]) == (500.0,)
    assert struct.unpack("!I", data[-4:]) == (zlib.crc32(data[:-4]),)


@given(st.binary(max_size=80))
def test_fuzzed_datagrams_are_malformed_or_valid_never_a_crash(data):
    r = receiver()
    r.accept(data, 0.0)
    assert r.stats.received == 1
    assert r.stats.accepted + r.stats.malformed + r.stats.bad_version <= 1


@given(st.integers(0, 27), st.integers(1, 255))
def test_any_corrupted_byte_fails_the_crc(index, xor):
    data = bytearray(msg(1, 0.0))
    data[index] ^= xor
    with pytest.raises(MalformedMessageError):
        decode_message(bytes(data))


def test_other_versions_are_refused_and_counted():
    r = receiver()
    assert r.accept(msg(1, 0.0, version=LINK_VERSION + 1), 0.0) is None
    assert r.stats.bad_version == 1


def test_out_of_order_and_repeated_messages_are_dropped_and_gaps_counted():
    r = receiver()
    assert r.accept(msg(1, 0.00), 0.001).seq == 1
    assert r.accept(msg(4, 0.03), 0.031).seq == 4
    assert r.accept(msg(3, 0.02), 0.032) is None  # late
    assert r.accept(msg(4, 0.03), 0.033) is None  # repeated
    assert r.stats.out_of_order == 2 and r.stats.lost == 2


def test_sequence_numbers_wrap_around():
    assert seq_newer(0, SEQ_MOD - 1) and not seq_newer(SEQ_MOD - 1, 0)
    r = receiver()
    assert r.accept(msg(SEQ_MOD - 1, 0.0), 0.0) is not None
    assert r.accept(msg(0, 0.01), 0.01) is not None
    assert r.stats.lost == 0


def test_stale_messages_are_dropped():
    r = receiver()
    r.accept(msg(1, 10.0), 5.0)  # clocks differ by -5 s: the link does not care
    assert r.accept(msg(2, 10.02), 5.02 + MAX_AGE_S / 2) is not None
    assert r.accept(msg(3, 10.04), 5.04 + 2 * MAX_AGE_S) is None  # queued too long
    assert r.stats.stale == 1
    assert r.accept(msg(4, 10.06), 5.061) is not None


def test_a_sender_clock_jump_back_rebases_instead_of_dropping():
    r = receiver()
    r.accept(msg(1, 100.0), 1.0)
    assert r.accept(msg(2, 40.0), 1.02) is not None  # sender jumped back 60 s
    assert r.stats.clock_jumps == 1
    assert r.accept(msg(3, 40.02), 1.04) is not None


def test_a_receiver_clock_jump_forward_rebases_after_consistent_evidence():
    r = receiver()
    r.accept(msg(1, 0.0), 0.0)
    accepted = [r.accept(msg(k, 0.02 * k), 0.02 * k + 30.0) for k in range(2, 2 + REBASE_COUNT)]
    assert accepted[:-1] == [None] * (REBASE_COUNT - 1) and accepted[-1] is not None
    assert r.stats.clock_jumps == 1 and r.stats.stale == REBASE_COUNT - 1
    assert r.accept(msg(9, 0.2), 30.2) is not None


def test_over_real_sockets():
    r = LinkReceiver()
    s = LinkSender(r.address)
    try:
        for k in range(5):
            s.send(KIND_COMMAND, [float(k)] * 12, FLAG_FRESH)
        s.send(KIND_HEARTBEAT)
        s.send_raw(b"garbage")
        newest = r.receive(timeout=2.0)
        assert newest is not None and newest.kind == KIND_HEARTBEAT and newest.seq == 6
        assert r.stats.accepted == 6 and r.stats.malformed <= 1
    finally:
        s.close()
        r.close()


def test_bad_arguments_are_validation_errors():
    with pytest.raises(ValidationError, match=r"link\.kind"):
        encode_message(Message(9, 1, 0))
    with pytest.raises(ValidationError, match=r"link\.max_age_s"):
        LinkReceiver(max_age_s=0, open_socket=False)
