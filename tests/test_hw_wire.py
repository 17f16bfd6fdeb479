"""The driver (dynamixel-sdk) against the emulator (hardware.protocol, written apart):
the bytes on the wire for every instruction the driver sends, the replies it decodes
(including stuffed values) and the start-up sequence."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest

from hardware.bus import _DRAIN_S, READ_ADDRESS, READ_LENGTH, TRANSACTION_SLACK_S, ServoBus
from hardware.control_table import ADDR, REGISTERS
from hardware.errors import BusError
from hardware.emulator import Emulator
from hardware.protocol import BROADCAST_ID, encode_instruction, encode_status
from hardware.testing import HostStack, example_config


@pytest.fixture(scope="module")
def config():
    return example_config()


@pytest.fixture
def stack(config):
    s = HostStack.start(config, board=False, startup=False)
    yield s
    s.close()


def _sent(emu, name=None):
    return [r for r in emu.bus.wire if r.direction == "in" and r.packet is not None
            and (name is None or r.packet.name == name)]


def _out(emu):
    return [r.data for r in emu.bus.wire if r.direction == "out"]


def test_ping_read_write_reboot_bytes(stack):
    bus, emu = stack.bus, stack.emulator
    emu.bus.wire.clear()
    assert bus.ping(7).ok
    assert bus.read(7, "present_input_voltage", 2) == 111
    bus.write(7, "led", 1, 1)
    bus.reboot(7)
    sent = [r.data for r in _sent(emu)]
    assert sent == [encode_instruction(7, "PING"),
                    encode_instruction(7, "READ", struct.pack("<HH", 144, 2)),
                    encode_instruction(7, "WRITE", struct.pack("<H", 65) + b"\x01"),
                    encode_instruction(7, "REBOOT")]
    assert _out(emu) == [encode_status(7, 0, struct.pack("<HB", 1090, 46)),
                         encode_status(7, 0, struct.pack("<H", 111)),
                         encode_status(7, 0), encode_status(7, 0)]
    assert emu.servos[7].reboots == 1


@pytest.mark.parametrize("name, size", [("hardware_error_status", 1), ("present_input_voltage", 2),
                                        ("present_position", 4)])
def test_a_late_write_status_is_not_read_as_data(stack, name, size):
    """A status with no parameters that comes in while the host waits for a READ's answer
    (the late reply to a WRITE it gave up on) is not the data: the SDK alone takes its CRC
    for a 1-byte value and fails inside on a 4-byte one. The host waits it out and asks
    again."""
    bus, emu = stack.bus, stack.emulator
    expected = bus.read(7, name, size)
    emu.faults.stale_status = 1
    assert bus.read(7, name, size) == expected
    assert emu.bus.counts["stale"] == 1 and emu.faults.stale_status == 0


def test_a_late_write_status_is_not_a_ping_reply(stack, config):
    bus, emu = stack.bus, stack.emulator
    emu.faults.stale_status = 1
    ping = bus.ping(7)
    model = next(j.model for j in config.joints if j.id == 7)
    assert ping.ok and (ping.model_number, ping.firmware) == (model.number, 46)


_DISTINCT = ("firmware_version", "operating_mode", "temperature_limit", "shutdown", "secondary_id")


@pytest.mark.parametrize("case", ["in the first drain", "early in the second try", "late in the second try",
                                  "in the third try"])
def test_a_reply_after_the_timeout_answers_no_later_read(stack, config, case):
    """One reply that comes after the host's reply timeout is waited out: neither it nor
    the retry's reply answers the next READ, which would shift every value after it by
    one register (the five read here differ at the factory)."""
    bus, emu = stack.bus, stack.emulator
    lt = config.bus.latency_timer_ms
    timeout = 2 * lt + 2 + 1000 * TRANSACTION_SLACK_S          # ms, the wire time aside
    drain = 1000 * _DRAIN_S + 2 * lt
    late_ms = {"in the first drain": timeout + drain / 2, "early in the second try": timeout + drain + timeout / 3,
               "late in the second try": timeout + drain + 0.9 * timeout,
               "in the third try": 2 * (timeout + drain) + timeout / 3}[case]
    factory = {r.name: r.default for r in REGISTERS if r.name in _DISTINCT}
    assert len(set(factory.values())) == len(_DISTINCT)
    emu.faults.next_reply_delay = late_ms / 1000
    assert {name: bus.read(7, name, 1) for name in _DISTINCT} == factory
    assert emu.faults.next_reply_delay == 0


def test_sync_write_and_fast_sync_read_bytes(stack, config):
    bus, emu = stack.bus, stack.emulator
    ids = list(config.ids)
    goals = np.array([j.tick_min + 3 * k for k, j in enumerate(config.joints)])
    for sv in emu.servos.values():
        sv.set("return_delay_time", 0)           # as start-up sets it
    emu.bus.wire.clear()
    bus.write_goals(goals)
    state = bus.read_state()
    assert state.ok
    sent = [r.data for r in _sent(emu)]
    expected_write = struct.pack("<HH", ADDR["goal_position"], 4) + b"".join(
        bytes([i]) + struct.pack("<i", int(g)) for i, g in zip(ids, goals))
    assert sent[0] == encode_instruction(BROADCAST_ID, "SYNC_WRITE", expected_write)
    assert sent[1] == encode_instruction(BROADCAST_ID, "FAST_SYNC_READ",
                                         struct.pack("<HH", READ_ADDRESS, READ_LENGTH) + bytes(ids))
    assert [emu.servos[i].get("goal_position") for i in ids] == goals.tolist()
    # one status packet from the broadcast ID: ERR ID DATA(10) CRC per servo
    reply = _out(emu)[-1]
    assert reply[4] == BROADCAST_ID and reply[7] == 0x55
    assert struct.unpack_from("<H", reply, 5)[0] == 1 + len(ids) * (READ_LENGTH + 4)


def test_factory_return_delay_makes_the_group_read_time_out(stack):
    """Why start-up sets Return Delay Time to 0: 29 servos x 500 us (factory) is longer
    than the SDK's reply timeout (wire time + 2 x LATENCY_TIMER + 2 ms)."""
    results = [stack.bus.read_state() for _ in range(8)]
    failed = [r for r in results if not r.ok]
    # most reads time out; a host preempted by other load waits longer and catches some
    assert len(failed) >= 2 and "no status packet" in failed[0].result


def test_sync_read_bytes_one_status_per_servo(config):
    cfg = config.replace(bus=dataclasses.replace(config.bus, fast_sync_read=False))
    with HostStack.start(cfg, board=False, startup=False) as s:
        for sv in s.emulator.servos.values():
            sv.set("return_delay_time", 0)
        s.emulator.bus.wire.clear()
        assert s.bus.read_state().ok
        sent = [r.data for r in _sent(s.emulator)]
        assert sent == [encode_instruction(BROADCAST_ID, "SYNC_READ",
                                           struct.pack("<HH", READ_ADDRESS, READ_LENGTH) + bytes(cfg.ids))]
        assert len(_out(s.emulator)) == len(cfg.ids)
        assert [r[4] for r in _out(s.emulator)] == list(cfg.ids)


@pytest.mark.parametrize("fast", [True, False])
def test_a_late_status_fails_one_group_read_and_no_more(config, fast):
    """A stray status ahead of the group read's replies fails that read with the reason
    (the safety layer holds), not inside the SDK, and the next read is whole again."""
    cfg = config.replace(bus=dataclasses.replace(config.bus, fast_sync_read=fast))
    with HostStack.start(cfg, board=False, startup=False) as s:
        for sv in s.emulator.servos.values():
            sv.set("return_delay_time", 0)
        s.emulator.faults.stale_status = 1
        state = s.bus.read_state()
        assert not state.ok
        assert ("not from the broadcast ID" if fast else f"ID {cfg.ids[0]} ") in state.result
        s.bus.drain()
        assert s.bus.read_state().ok


@pytest.mark.parametrize("fast", [True, False])
def test_stuffed_reply_values_decode(config, fast):
    """Load -1 and velocity -3 put FF FF FD into a reply; the emulator stuffs it, the
    driver must read back -1, -3 and every servo's position."""
    cfg = config.replace(bus=dataclasses.replace(config.bus, fast_sync_read=fast))
    with HostStack.start(cfg, board=False, startup=False) as s:
        emu = s.emulator
        emu.physics.before_read = lambda bus, group=True: None      # freeze the registers
        emu.bus.before_read = emu.physics.before_read
        for k, sv in enumerate(emu.servos.values()):
            sv.set("return_delay_time", 0)        # as start-up sets it (factory: 500 us each)
            sv.set("present_load", -1)
            sv.set("present_velocity", -3)
            sv.set("present_position", 1900 + k)
        state = s.bus.read_state()
        assert state.ok, state.result
        assert any(b"\xff\xff\xfd\xfd" in r for r in _out(emu))
        assert state.effort.tolist() == [-1] * len(cfg.ids)
        assert state.velocity.tolist() == [-3] * len(cfg.ids)
        assert state.position.tolist() == [1900 + k for k in range(len(cfg.ids))]


def test_the_sdk_alone_misreads_a_stuffed_fast_sync_read(config):
    """The pitfall hardware.bus works around: GroupSyncRead.fastSyncRead does not
    remove stuffing, so servos after a stuffed value are misread (or the read fails)."""
    import dynamixel_sdk as sdk
    with HostStack.start(config, board=False, startup=False) as s:
        emu = s.emulator
        emu.bus.before_read = lambda bus, group=True: None
        for k, sv in enumerate(emu.servos.values()):
            sv.set("return_delay_time", 0)
            sv.set("present_load", -1)
            sv.set("present_velocity", -3)
            sv.set("present_position", 1900 + k)
        g = sdk.GroupSyncRead(s.bus.port, s.bus.ph, READ_ADDRESS, READ_LENGTH)
        for i in config.ids:
            g.addParam(i)
        result = g.fastSyncRead()
        s.bus.port.is_using = False
        got = [g.getData(i, ADDR["present_position"], 4) for i in config.ids]
        assert not (result == sdk.COMM_SUCCESS and got == [1900 + k for k in range(len(config.ids))])


def test_stuffed_instruction_value(stack):
    """A WRITE whose data holds FF FF FD goes out stuffed (dynamixel-sdk alone sends it
    unstuffed: hardware.bus.packet_handler fixes that), and the emulator unstuffs it."""
    bus, emu = stack.bus, stack.emulator
    value = int.from_bytes(b"\xff\xff\xfd\x00", "little")       # Goal Velocity, 4 B
    emu.bus.wire.clear()
    bus.write(3, "goal_velocity", 4, value)
    raw = _sent(emu)[0].data
    assert raw == encode_instruction(3, "WRITE", struct.pack("<H", 104) + b"\xff\xff\xfd\x00")
    assert b"\xff\xff\xfd\xfd" in raw
    assert emu.servos[3].table[104:108] == b"\xff\xff\xfd\x00"


def test_startup_sequence(config):
    emu = Emulator.for_config(config)
    with emu:
        with ServoBus(config, emu.bus_path) as bus:
            report = bus.startup()
        seq = [(r.packet.name, r.packet.dxl_id, struct.unpack_from("<H", r.packet.params)[0]
                if r.packet.name in ("READ", "WRITE", "SYNC_WRITE", "FAST_SYNC_READ") else None)
               for r in _sent(emu)]
    # a reply that times out on a busy host is retried (ServoBus.attempts): the same
    # request twice in a row; the order of the transactions is what is checked here
    seq = [s for k, s in enumerate(seq) if k == 0 or s != seq[k - 1]]
    ids = list(config.ids)
    n = len(ids)
    assert seq[:n] == [("PING", i, None) for i in ids]
    assert seq[n:2 * n] == [("READ", i, ADDR["present_input_voltage"]) for i in ids]
    # per servo: torque off, watchdog cleared, error status, then each EEPROM value read
    # and (factory values differ) written
    first = seq[2 * n:2 * n + 11]
    a = ADDR
    assert first == [("WRITE", 1, a["torque_enable"]), ("WRITE", 1, a["bus_watchdog"]),
                     ("READ", 1, a["hardware_error_status"]),
                     ("READ", 1, a["return_delay_time"]), ("WRITE", 1, a["return_delay_time"]),
                     ("READ", 1, a["operating_mode"]),
                     ("READ", 1, a["max_position_limit"]), ("WRITE", 1, a["max_position_limit"]),
                     ("READ", 1, a["min_position_limit"]), ("WRITE", 1, a["min_position_limit"]),
                     ("WRITE", 2, a["torque_enable"])]
    tail = seq[-(n + 2):]
    assert tail[0] == ("FAST_SYNC_READ", BROADCAST_ID, READ_ADDRESS)
    assert tail[1] == ("SYNC_WRITE", BROADCAST_ID, a["goal_position"])
    assert tail[2:] == [("WRITE", i, a["torque_enable"]) for i in ids]
    for j in config.joints:
        s = emu.servos[j.id]
        assert s.torque and s.get("return_delay_time") == 0 and s.get("operating_mode") == 3
        assert (s.get("min_position_limit"), s.get("max_position_limit")) == (j.tick_min, j.tick_max)
        assert s.get("bus_watchdog") == 0             # armed when the loop starts
        assert s.get("goal_position") == s.get("present_position") == report.positions[j.id]
    assert len(report.changed) == 3 * n


def test_arming_the_watchdog_is_one_sync_write_read_back_at_once(config):
    """Every servo's watchdog starts at the same instant (no servo waits out the others'
    writes), and the values are read back in one SYNC_READ."""
    emu = Emulator.for_config(config)
    with emu:
        with ServoBus(config, emu.bus_path) as bus:
            bus.startup()
            emu.bus.wire.clear()
            bus.arm_watchdog()
            sent = [r.data for r in _sent(emu)]
            ids = list(config.ids)
            a = ADDR["bus_watchdog"]
            assert sent == [encode_instruction(BROADCAST_ID, "SYNC_WRITE", struct.pack("<HH", a, 1) + b"".join(
                                bytes([i, 4]) for i in ids)),
                            encode_instruction(BROADCAST_ID, "SYNC_READ", struct.pack("<HH", a, 1) + bytes(ids))]
            assert all(s.get("bus_watchdog") == 4 for s in emu.servos.values())      # 80 ms / 20 ms
            emu.servos[ids[3]].set("bus_watchdog", -1)
            assert bus.tripped_watchdogs() == (ids[3],)
            emu.faults.drop_replies = -1
            with pytest.raises(BusError, match=r"arming the Bus Watchdog \(80 ms\) failed: no complete SYNC_READ"):
                bus.arm_watchdog()
            emu.faults.drop_replies = 0
            bus.torque_off_all()


def test_second_startup_writes_no_eeprom(config):
    emu = Emulator.for_config(config)
    with emu:
        for expected in (3 * len(config.ids), 0):
            with ServoBus(config, emu.bus_path) as bus:
                assert len(bus.startup().changed) == expected
                bus.torque_off_all()


def test_the_sdk_alone_sends_an_unstuffed_instruction():
    import dynamixel_sdk as sdk
    pkt = [0] * 16
    pkt[4], pkt[5], pkt[6], pkt[7] = 3, 9, 0, 3
    pkt[8:14] = [104, 0, 0xFF, 0xFF, 0xFD, 0x00]
    sdk.Protocol2PacketHandler().addStuffing(pkt)       # what txPacket does
    assert pkt[5] == 9 and 0xFD not in pkt[13:14]         # still unstuffed in the caller's list
