"""P2OS codec: byte vectors from the protocol sheet (section 2.4, 5.1), round trips, and parser properties."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.errors import ProtocolError
from drivers.p2os.codec import (Cmd, Packet, Parser, checksum, decode_config, decode_encoder, decode_sip,
                                decode_sync2, encode, encode_str, encode_vel2, frame)

H = bytes.fromhex

# (encoded by us, bytes printed in the sheet section 2.4)
SHEET_VECTORS = [
    (encode(Cmd.SYNC0), "FA FB 03 00 00 00"),
    (encode(Cmd.SYNC1), "FA FB 03 01 00 01"),
    (encode(Cmd.SYNC2), "FA FB 03 02 00 02"),
    (encode(Cmd.SETO), "FA FB 03 07 00 07"),
    (encode(Cmd.ENABLE, 1), "FA FB 06 04 3B 01 00 05 3B"),
    (encode(Cmd.ENABLE, 0), "FA FB 06 04 3B 00 00 04 3B"),
    (encode(Cmd.OPEN, 1), "FA FB 06 01 3B 01 00 02 3B"),
    (encode(Cmd.CLOSE, 1), "FA FB 06 02 3B 01 00 03 3B"),
    (encode(Cmd.VEL, 300), "FA FB 06 0B 3B 2C 01 37 3C"),
    (encode(Cmd.VEL, -300), "FA FB 06 0B 1B 2C 01 37 1C"),
    (encode(Cmd.RVEL, -20), "FA FB 06 15 1B 14 00 29 1B"),
    (encode(Cmd.STOP), "FA FB 03 1D 00 1D"),
    (encode(Cmd.SONAR, 0), "FA FB 06 1C 3B 00 00 1C 3B"),
    (encode(Cmd.CONFIG, 1), "FA FB 06 12 3B 01 00 13 3B"),
    (encode(Cmd.ENCODER, 2), "FA FB 06 13 3B 02 00 15 3B"),
    (encode(Cmd.HOSTBAUD, 2), "FA FB 06 32 3B 02 00 34 3B"),
    (encode_vel2(-5, 5), "FA FB 06 20 1B FB 04 1B 1F"),
    (encode_str(42, b"hi"), "FA FB 08 2A 2B 02 68 69 00 95 93"),
    (frame(H("0F 2B 04 0A 3C 0A 40")), "FA FB 09 0F 2B 04 0A 3C 0A 40 4F 7F"),
]


@pytest.mark.parametrize("ours, sheet", SHEET_VECTORS)
def test_encoders_match_sheet(ours: bytes, sheet: str) -> None:
    assert ours == H(sheet)


def test_checksum_odd_byte_is_xored_into_low_byte() -> None:
    assert checksum(H("0F 2B 04 0A 3C 0A 40")) == 0x4F7F
    assert checksum(b"") == 0


def test_arguments_out_of_range_are_refused() -> None:
    with pytest.raises(ValueError):
        encode(Cmd.VEL, 70000)
    with pytest.raises(ValueError):
        encode_vel2(200, 0)
    with pytest.raises(ValueError):
        encode_str(42, b"x" * 200)


def test_sheet_sip_example_decodes() -> None:
    raw = H("FA FB 28 32 E8 03 FF 7F 00 04 00 00 00 00 7C 00 00 00 00 01 00 00 02 00 F4 01 01 88 13 "
            "00 00 00 FF 00 7D 00 00 00 00 00 00 46 E9")
    (p,) = Parser().feed(raw)
    sip = decode_sip(p)
    assert (sip.xpos, sip.ypos, sip.thpos) == (1000, 32767, 1024)
    assert sip.battery == 124 and sip.flags == 1 and not sip.moving
    assert sip.sonars == ((0, 500), (1, 5000))
    assert sip.digin == 0xFF and sip.battery_x10 == 125
    assert sip.rotvel == 0 and sip.fault_flags == 0 and sip.latvel is None


def test_sync2_reply_and_encoder_packet_from_sheet() -> None:
    parser = Parser()
    (p,) = parser.feed(H("FA FB 1B 02 4D 79 52 6F 62 6F 74 00 50 69 6F 6E 65 65 72 00 70 33 64 78 2D 73 68 00 B7 74"))
    assert decode_sync2(p) == ("MyRobot", "Pioneer", "p3dx-sh")
    (e,) = parser.feed(H("FA FB 0B 90 E8 03 00 00 18 FC FF FF 90 00"))
    assert decode_encoder(e) == (1000, -1000)


def test_short_sip_is_a_protocol_error() -> None:
    with pytest.raises(ProtocolError):
        decode_sip(Packet(0x32, bytes(10)))
    with pytest.raises(ProtocolError):  # claims 3 sonar readings, carries none
        decode_sip(Packet(0x32, bytes(18) + b"\x03"))


def test_short_config_packet_is_tolerated() -> None:
    body = b"Pioneer\x00p3dx\x00SIM\x00\x00" + (9999).to_bytes(2, "little")
    cfg = decode_config(Packet(0x20, body))
    assert cfg["robot_class"] == "Pioneer" and cfg["subclass"] == "p3dx" and cfg["rot_vel_top"] == 9999
    assert "watchdog" not in cfg


def test_false_header_inside_data_and_fa_fa_fb() -> None:
    good = encode(Cmd.VEL, 300)
    # a stray FA before the header, and a fake header (FA FB 09 ...) that fails its checksum
    stream = b"\xfa" + good + b"\xfa\xfb\x09\x01\x02" + good
    assert Parser().feed(stream) == [Packet(0x0B, H("3B 2C 01"))] * 2


# ---- properties ------------------------------------------------------------

bodies = st.binary(min_size=1, max_size=40)


@st.composite
def chunked(draw, data: bytes) -> list[bytes]:
    cuts = sorted(draw(st.lists(st.integers(0, len(data)), max_size=8)))
    out, last = [], 0
    for c in cuts + [len(data)]:
        out.append(data[last:c])
        last = c
    return out


@settings(max_examples=150, deadline=None)
@given(st.lists(bodies, min_size=1, max_size=5), st.data())
def test_round_trip_any_chunking(items: list[bytes], data) -> None:
    stream = b"".join(frame(b) for b in items)
    parser = Parser()
    got = []
    for chunk in data.draw(chunked(stream)):
        got += parser.feed(chunk)
    assert [bytes([p.type]) + p.data for p in got] == items


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), bodies, st.data())
def test_garbage_never_raises_and_next_good_packet_is_recovered(garbage: bytes, body: bytes, data) -> None:
    good = frame(body)
    copies = 260 // len(good) + 2  # enough stream after the garbage to outrun any false length byte
    parser = Parser()
    got = []
    for chunk in data.draw(chunked(garbage + good * copies)):
        got += parser.feed(chunk)
    recovered = [bytes([p.type]) + p.data for p in got]
    # a false header in the garbage that passes its checksum could at worst swallow one copy
    assert recovered.count(body) >= copies - 1
    assert recovered[-1] == body


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_only_yield_checksummed_packets(noise: bytes) -> None:
    for p in Parser().feed(noise):
        raw = frame(bytes([p.type]) + p.data)
        assert raw in noise  # every packet returned was really on the wire, checksum and all
