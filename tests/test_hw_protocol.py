"""Laws of the packet codecs: Dynamixel Protocol 2.0 (hardware.protocol), COBS and the
sensor-board frame (hardware.cobs, hardware.board_frame). Hypothesis states them over
arbitrary bytes; the golden packets are the ROBOTIS e-manual's examples."""

from __future__ import annotations

import binascii

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware import cobs
from hardware.board_frame import BoardFrame, FrameError, decode_frame, encode_frame
from hardware.protocol import (HEADER, PacketParser, crc16, encode_instruction, encode_packet, encode_status,
                               stuff, unstuff)

# bodies rich in the bytes that matter for stuffing
body_bytes = st.lists(st.sampled_from([0xFF, 0xFD, 0x00, 0x55, 0x01]) | st.integers(0, 255),
                      max_size=64).map(bytes)


def test_golden_packets_of_the_emanual():
    # PING ID 1, its status (model 1030, firmware 38), READ of Present Position (132, 4 B)
    assert encode_instruction(1, "PING").hex(" ") == "ff ff fd 00 01 03 00 01 19 4e"
    assert encode_status(1, 0, bytes([0x06, 0x04, 0x26])).hex(" ") == "ff ff fd 00 01 07 00 55 00 06 04 26 65 5d"
    assert encode_instruction(1, "READ", bytes([0x84, 0, 4, 0])).hex(" ") == "ff ff fd 00 01 07 00 02 84 00 04 00 1d 15"


def test_crc_table_agrees_with_dynamixel_sdk():
    # two independent implementations (the SDK's table is hard-coded, ours is computed)
    from dynamixel_sdk import Protocol2PacketHandler
    sdk = Protocol2PacketHandler()
    for data in (b"", b"\x00", HEADER + b"\x01\x03\x00\x01", bytes(range(256))):
        assert crc16(data) == sdk.updateCRC(0, list(data), len(data))


@given(body_bytes)
def test_unstuff_inverts_stuff(body):
    assert unstuff(stuff(body)) == body


@given(body_bytes)
def test_stuffed_body_never_holds_a_header(body):
    s = stuff(body)
    # every FF FF FD is followed by the stuffing FD, so FF FF FD 00 (a header) cannot occur
    assert HEADER not in s
    i = s.find(b"\xff\xff\xfd")
    while i >= 0:
        assert s[i + 3:i + 4] == b"\xfd"
        i = s.find(b"\xff\xff\xfd", i + 4)


@given(body_bytes)
def test_stuffing_adds_one_byte_per_pattern(body):
    s = stuff(body)
    assert len(s) - len(body) == s.count(b"\xff\xff\xfd\xfd")


@given(st.integers(0, 0xFE), st.integers(0, 255), body_bytes, st.lists(st.integers(1, 7), max_size=40))
def test_parser_round_trip_in_any_chunking(dxl_id, inst, params, cuts):
    pkt = encode_packet(dxl_id, inst, params)
    stream = b"\x00\xff\x13" + pkt + pkt          # garbage first, then two packets
    parser, events, i = PacketParser(), [], 0
    for c in cuts:
        events += parser.feed(stream[i:i + c])
        i += c
    events += parser.feed(stream[i:])
    good = [e.packet for e in events if e.packet is not None]
    assert len(good) == 2
    for p in good:
        assert (p.dxl_id, p.inst, p.params, p.raw) == (dxl_id, inst, params, pkt)


@settings(max_examples=60)
@given(st.integers(0, 0xFC), body_bytes, st.data())
def test_crc_detects_every_single_bit_flip(dxl_id, params, data):
    pkt = bytearray(encode_status(dxl_id, 0, params))
    bit = data.draw(st.integers(7 * 8, 8 * len(pkt) - 1))     # after the header and length
    pkt[bit // 8] ^= 1 << (bit % 8)
    events = PacketParser().feed(bytes(pkt))
    assert not any(e.packet is not None and e.packet.raw == bytes(pkt) for e in events)


@given(st.binary(max_size=600))
def test_cobs_round_trip_without_zeros(data):
    enc = cobs.encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + 1 + len(data) // 254
    assert cobs.decode(enc) == data


frames = st.builds(BoardFrame, st.integers(0, 0xFFFF), st.integers(0, 0xFFFFFFFF),
                   st.tuples(st.integers(0, 1023), st.integers(0, 1023)),
                   st.lists(st.integers(0, 1023), max_size=48).map(tuple))


@given(frames)
def test_board_frame_round_trip(frame):
    wire = encode_frame(frame)
    assert wire.endswith(b"\x00") and wire.count(0) == 1
    assert decode_frame(wire[:-1]) == frame


@settings(max_examples=60)
@given(frames, st.data())
def test_board_frame_crc_detects_single_bit_flips(frame, data):
    raw = bytearray(cobs.decode(encode_frame(frame)[:-1]))
    bit = data.draw(st.integers(0, 8 * len(raw) - 1))
    raw[bit // 8] ^= 1 << (bit % 8)
    with pytest.raises(FrameError):
        decode_frame(cobs.encode(bytes(raw)))


def test_a_frame_past_the_formats_electrode_count_is_bad():
    """n is 0..48 (MAX_ELECTRODES): a frame claiming 60, CRC and length consistent, is a
    bad frame, as encode_frame refuses to write one."""
    import struct

    from hardware.board_frame import MAX_ELECTRODES, crc_ccitt
    n = MAX_ELECTRODES + 12
    payload = struct.pack("<BHIHHB", 1, 5, 7, 2000, 5000, n) + struct.pack(f"<{n}H", *[9999] * n)
    crc = crc_ccitt(payload)
    with pytest.raises(FrameError, match="60 electrodes, more than the format's 48"):
        decode_frame(cobs.encode(payload + bytes([crc & 0xFF, crc >> 8])))


def test_board_frame_layout_byte_by_byte():
    # the documented layout: version, seq, time, fsr0, fsr1, n, electrodes, CRC (LE)
    wire = encode_frame(BoardFrame(0x0102, 0x0A0B0C0D, (300, 1023), (5, 250)))
    raw = cobs.decode(wire[:-1])
    payload = bytes([1, 0x02, 0x01, 0x0D, 0x0C, 0x0B, 0x0A, 0x2C, 0x01, 0xFF, 0x03, 2, 5, 0, 0xFA, 0])
    crc = binascii.crc_hqx(payload, 0xFFFF)
    assert raw == payload + bytes([crc & 0xFF, crc >> 8])
