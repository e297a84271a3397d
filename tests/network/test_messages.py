"""The wire form of the network's messages: round trips, garbage refused, signatures checked."""

from __future__ import annotations

import pytest
from hypothesis import given, strategies as st

from network.messages import Guidance, MessageError, Probe, Sighting, decode, encode

names = st.text(min_size=1, max_size=8)
finite = st.floats(allow_nan=False, allow_infinity=False, width=32)


@given(names, finite, names, finite, finite, st.tuples(st.integers(0, 99), st.integers(0, 99)), finite, st.booleans())
def test_a_sighting_survives_the_wire(sender, t, robot, u, v, cell, heading, fk):
    m = Sighting(sender, t, robot, u, v, cell, heading, fk)
    assert decode(encode(m)) == m
    assert decode(encode(m, b"k"), b"k") == m


@given(st.binary(max_size=200))
def test_garbage_is_a_message_error_never_a_crash(data):
    with pytest.raises(MessageError):
        decode(data)


@given(st.dictionaries(st.text(max_size=6), st.one_of(st.integers(), st.text(max_size=4), st.none()), max_size=6))
def test_json_that_is_not_a_message_is_refused(d):
    import json
    with pytest.raises(MessageError):
        decode(json.dumps({**d, "type": d.get("type", "probe")}).encode())


def test_wrong_types_are_named():
    with pytest.raises(MessageError, match=r"probe\.path"):
        decode(b'{"type":"probe","sender":"A","t":1,"call_id":"c","robot":"r","path":"AB","to":"B"}')


def test_a_message_signed_with_another_key_or_unsigned_is_refused():
    g = Guidance("A", 1.0, "r1", "c", 0, 0.5)
    with pytest.raises(MessageError, match="signature"):
        decode(encode(g, b"intruder"), b"network")
    with pytest.raises(MessageError, match="unsigned"):
        decode(encode(g), b"network")
    p = Probe("A", 1.0, "c", "r1", ("A",), "B")
    assert decode(encode(p, b"network"), b"network") == p
