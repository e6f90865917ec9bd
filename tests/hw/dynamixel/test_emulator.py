"""The pty emulator against the real dynamixel_sdk (no ihmkit driver in between)."""

import os
import termios
import threading

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import make_port_handler
from ihmkit.hw.dynamixel.emulator import DxlEmulator, _stuff, _unstuff, crc16

sdk = pytest.importorskip("dynamixel_sdk")

X2 = {20: "XM430-W350", 21: "XM430-W350"}
P1 = {1: "RX-28", 2: "MX-28"}


def _open_fds():
    return set(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else set()


@pytest.fixture
def port_factory():
    opened = []

    def make(emu, baud=57600):
        # The SDK's own PortHandler, with a latency allowance generous enough for a
        # loaded CI machine (these raw-SDK tests have no retries).
        port = make_port_handler(emu.port, latency_ms=100.0)
        assert port.setBaudRate(baud)
        opened.append(port)
        return port

    yield make
    for port in opened:
        if port.is_open:
            port.closePort()


def test_crc16_vendor_example_and_sdk_agree(rng):
    # e-manual example: ping to ID 1 is FF FF FD 00 01 03 00 01 19 4E
    assert crc16(bytes([0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01])) == 0x4E19
    ph = sdk.PacketHandler(2.0)
    for _ in range(20):
        data = bytes(rng.integers(0, 256, int(rng.integers(1, 40))).tolist())
        assert crc16(data) == ph.updateCRC(0, list(data), len(data))


def test_byte_stuffing_round_trip():
    body = bytes([0x55, 0x00, 0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD])
    stuffed = _stuff(body)
    assert stuffed == bytes([0x55, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD])
    assert _unstuff(stuffed) == body


def test_protocol2_ping_read_write_sync(clock, port_factory):
    with DxlEmulator(X2, clock=clock) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        assert ph.ping(port, 20) == (1020, 0, 0)
        assert ph.ping(port, 7)[1] == sdk.COMM_RX_TIMEOUT
        assert ph.read2ByteTxRx(port, 21, 0) == (1020, 0, 0)
        assert ph.write1ByteTxRx(port, 20, 64, 1) == (0, 0)
        assert ph.write1ByteTxRx(port, 21, 64, 1) == (0, 0)
        write = sdk.GroupSyncWrite(port, ph, 116, 4)
        write.addParam(20, list((2048 + 300).to_bytes(4, "little")))
        write.addParam(21, list((2048 - 300).to_bytes(4, "little")))
        assert write.txPacket() == 0
        assert ph.ping(port, 20)[1] == 0  # the write is processed before this reply
        clock.advance(5.0)
        read = sdk.GroupSyncRead(port, ph, 132, 4)
        read.addParam(20)
        read.addParam(21)
        assert read.txRxPacket() == 0
        assert read.getData(20, 132, 4) == 2348
        assert read.getData(21, 132, 4) == 1748
        assert emu.register(20, "goal_position") == 2348


def test_protocol2_broadcast_ping_finds_all(port_factory):
    with DxlEmulator(X2) as emu:
        port = port_factory(emu, 1000000)
        found, result = sdk.PacketHandler(2.0).broadcastPing(port)
        assert result == 0
        assert sorted(found) == [20, 21]
        assert found[20][0] == 1020


def test_protocol1_ping_read_write_sync_write(clock, port_factory):
    with DxlEmulator(P1, protocol=1.0, clock=clock) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(1.0)
        assert ph.ping(port, 1) == (28, 0, 0)
        assert ph.ping(port, 2) == (29, 0, 0)
        assert ph.ping(port, 3)[1] == sdk.COMM_RX_TIMEOUT
        for dxl_id in (1, 2):
            assert ph.write1ByteTxRx(port, dxl_id, 24, 1) == (0, 0)
        write = sdk.GroupSyncWrite(port, ph, 30, 2)
        write.addParam(1, [0x00, 0x03])  # 768
        write.addParam(2, [0x00, 0x0A])  # 2560
        assert write.txPacket() == 0
        assert ph.ping(port, 1)[1] == 0
        clock.advance(5.0)
        assert ph.read2ByteTxRx(port, 1, 36) == (768, 0, 0)
        assert ph.read2ByteTxRx(port, 2, 36) == (2560, 0, 0)


def test_motion_respects_speed_limit(clock, port_factory):
    with DxlEmulator({20: "XM430-W350"}, clock=clock) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        ph.write4ByteTxRx(port, 20, 112, 50)  # profile velocity 50 * 0.229 rpm
        ph.write1ByteTxRx(port, 20, 64, 1)
        ph.write4ByteTxRx(port, 20, 116, 4000)
        clock.advance(1.0)
        moved = ph.read4ByteTxRx(port, 20, 132)[0] - 2048
        ticks_per_s = 50 * 0.229 / 60 * 4096
        assert moved == pytest.approx(ticks_per_s, abs=1.0)
        assert ph.read1ByteTxRx(port, 20, 122)[0] == 1  # still moving
        clock.advance(60.0)
        assert ph.read4ByteTxRx(port, 20, 132)[0] == 4000


def test_eeprom_refused_with_torque_on(port_factory):
    with DxlEmulator({20: "XM430-W350"}) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        ph.write1ByteTxRx(port, 20, 64, 1)
        assert ph.write1ByteTxRx(port, 20, 11, 1) == (0, 7)  # access error
        assert emu.register(20, "operating_mode") == 3
        ph.write1ByteTxRx(port, 20, 64, 0)
        assert ph.write1ByteTxRx(port, 20, 11, 1) == (0, 0)
        assert emu.register(20, "operating_mode") == 1


def test_faults_drop_corrupt_truncate(port_factory):
    with DxlEmulator({20: "XM430-W350"}) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        emu.drop_replies(1)
        assert ph.ping(port, 20)[1] == sdk.COMM_RX_TIMEOUT
        emu.corrupt_replies(1)
        assert ph.ping(port, 20)[1] == sdk.COMM_RX_CORRUPT
        emu.truncate_replies(1)
        ph.readTx(port, 20, 132, 4)
        rx, result = ph.rxPacket(port, False)
        assert result == 0 and (rx[5] | rx[6] << 8) - 4 == 2  # valid CRC, 2 of 4 bytes
        emu.misaddress_replies(1)
        ph.readTx(port, 20, 132, 4)
        rx, result = ph.rxPacket(port, False)
        assert result == 0 and rx[4] == 120  # valid CRC, wrong id
        assert ph.ping(port, 20) == (1020, 0, 0)


def test_hardware_error_sets_alert_and_reboot_clears(port_factory):
    with DxlEmulator({20: "XM430-W350"}) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        ph.write1ByteTxRx(port, 20, 64, 1)
        emu.set_hardware_error(20, 0x20)
        value, result, error = ph.read1ByteTxRx(port, 20, 70)
        assert (value, result, error) == (0x20, 0, 0x80)
        assert emu.register(20, "torque_enable") == 0
        ph.write1ByteTxRx(port, 20, 64, 1)
        assert emu.register(20, "torque_enable") == 0  # refused while faulted
        assert ph.reboot(port, 20)[0] == 0  # the reply still carries the alert bit
        assert ph.read1ByteTxRx(port, 20, 70) == (0, 0, 0)


def test_protocol1_hardware_error_in_error_byte(port_factory):
    with DxlEmulator({1: "RX-28"}, protocol=1.0) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(1.0)
        emu.set_hardware_error(1, 0x04)
        assert ph.read1ByteTxRx(port, 1, 43) == (30, 0, 0x04)
        emu.clear_hardware_error(1)
        assert ph.read1ByteTxRx(port, 1, 43) == (30, 0, 0)


def test_bus_watchdog_stops_velocity_mode(clock, port_factory):
    with DxlEmulator({20: "XM430-W350"}, clock=clock) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        ph.write1ByteTxRx(port, 20, 11, 1)  # velocity mode
        ph.write1ByteTxRx(port, 20, 98, 5)  # 100 ms
        ph.write1ByteTxRx(port, 20, 64, 1)
        ph.write4ByteTxRx(port, 20, 104, 100)
        clock.advance(0.05)
        start = ph.read4ByteTxRx(port, 20, 132)[0]
        clock.advance(10.0)  # host silent far longer than the watchdog
        after = ph.read4ByteTxRx(port, 20, 132)[0]
        ticks_per_s = 100 * 0.229 / 60 * 4096
        assert after - start == pytest.approx(0.1 * ticks_per_s, abs=2)
        assert ph.read1ByteTxRx(port, 20, 98)[0] == 0xFF  # tripped
        assert ph.write4ByteTxRx(port, 20, 104, 100)[1] == 6  # goal refused until cleared


def test_disconnect_makes_port_vanish_and_reconnect(port_factory):
    emu = DxlEmulator({20: "XM430-W350"})
    try:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        old = emu.port
        emu.disconnect()
        assert not emu.connected
        with pytest.raises((OSError, termios.error)):
            ph.ping(port, 20)
        port.is_using = False
        port.closePort()
        with pytest.raises((OSError, termios.error)):
            sdk.PortHandler(old).setBaudRate(57600)
        emu.reconnect()
        port2 = port_factory(emu)
        assert ph.ping(port2, 20) == (1020, 0, 0)
    finally:
        emu.close()


def test_close_leaks_no_threads_or_fds():
    before_fds = _open_fds()
    before_threads = threading.active_count()
    for _ in range(3):
        with DxlEmulator(X2) as emu:
            assert emu.connected
        emu.close()  # idempotent
    assert threading.active_count() == before_threads
    assert _open_fds() == before_fds


def test_rejects_bad_configuration():
    with pytest.raises(ConfigurationError):
        DxlEmulator({1: "RX-28"}, protocol=2.0)
    with pytest.raises(ConfigurationError):
        DxlEmulator({1: "XM430-W350"}, protocol=3.0)


def test_watchdog_fed_only_by_packets_that_reach_the_servo(clock, port_factory):
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}, clock=clock) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        ph.write1ByteTxRx(port, 20, 11, 1)
        ph.write1ByteTxRx(port, 20, 98, 5)
        ph.write1ByteTxRx(port, 20, 64, 1)
        ph.write4ByteTxRx(port, 20, 104, 50)
        read = sdk.GroupSyncRead(port, ph, 132, 4)
        read.addParam(21)  # only the other servo is polled
        for _ in range(10):
            clock.advance(0.03)
            assert read.txRxPacket() == 0
        assert emu.register(20, "bus_watchdog") == -1  # tripped (0xFF, signed)
        assert emu.register(21, "bus_watchdog") == 0


def test_why_ihmkit_checks_lengths_itself(port_factory):
    """The SDK's isAvailable passes a cut-off status packet whose CRC is valid, and
    getData then decodes CRC bytes as data: DynamixelBus checks each length itself."""
    with DxlEmulator({20: "XM430-W350"}) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(2.0)
        read = sdk.GroupSyncRead(port, ph, 132, 4)
        read.addParam(20)
        emu.truncate_replies(1)
        assert read.txRxPacket() == 0
        assert read.isAvailable(20, 132, 4)
        assert read.getData(20, 132, 4) != 2048  # garbage, not the true 2048


@pytest.mark.parametrize("protocol", [2.0, 1.0])
def test_truncate_counts_only_replies_that_carry_data(port_factory, protocol):
    servos = X2 if protocol == 2.0 else P1
    dxl_id = min(servos)
    address = 65 if protocol == 2.0 else 25  # LED
    with DxlEmulator(servos, protocol=protocol) as emu:
        port = port_factory(emu)
        ph = sdk.PacketHandler(protocol)
        emu.truncate_replies(1)
        assert ph.write1ByteTxRx(port, dxl_id, address, 1) == (0, 0)  # the ack is sent whole
        ph.readTx(port, dxl_id, 0, 2)  # model number: 2 data bytes
        rx, result = ph.rxPacket(port, False) if protocol == 2.0 else ph.rxPacket(port)
        assert result == 0
        nparams = (rx[5] | rx[6] << 8) - 4 if protocol == 2.0 else rx[3] - 2
        assert nparams == 1  # this reply was the one cut short
        assert ph.read2ByteTxRx(port, dxl_id, 0)[1:] == (0, 0)  # and only this one


def test_the_old_manual_clock_still_works_and_says_it_is_deprecated():
    from ihmkit.hw.dynamixel.emulator import ManualClock

    with pytest.warns(DeprecationWarning, match="ihmkit.sim.SimClock"):
        clock = ManualClock(1.0)
    clock.advance(0.5)
    assert clock() == 1.5
