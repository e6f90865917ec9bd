"""``ihmkit hw scan`` / ``ihmkit hw doctor`` against the pty emulator."""

import time

import pytest

from ihmkit import cli
from ihmkit.hw import dynamixel as dxl
from ihmkit.hw.dynamixel.cli import run_doctor
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.dynamixel.emulator import DxlEmulator

pytest.importorskip("dynamixel_sdk")


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    "argv", [["hw", "--help"], ["hw", "scan", "--help"], ["hw", "doctor", "--help"]]
)
def test_help(argv, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "--port" in out or "scan" in out


def test_hw_without_subcommand_prints_help(capsys):
    code, out, _ = run(["hw"], capsys)
    assert code == 2 and "scan" in out and "doctor" in out


def test_scan_protocol2_one_line_per_servo(capsys):
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        t0 = time.perf_counter()
        code, out, err = run(["hw", "scan", "--port", emu.port, "--baud", "1000000"], capsys)
        elapsed = time.perf_counter() - t0
    assert code == 0, err
    assert out.splitlines() == ["20 XM430-W350", "21 XM430-W350"]
    assert elapsed < 5.0


def test_scan_protocol1_finds_slow_servos(capsys):
    servos = {1: "RX-28", 3: "MX-28", 200: "RX-64"}
    with DxlEmulator(servos, protocol=1.0, reply_delay=0.008) as emu:
        t0 = time.perf_counter()
        code, out, err = run(
            ["hw", "scan", "--port", emu.port, "--baud", "1000000", "--protocol", "1.0"], capsys
        )
        elapsed = time.perf_counter() - t0
    assert code == 0, err
    assert out.splitlines() == ["1 RX-28", "3 MX-28", "200 RX-64"]
    assert elapsed < 10.0


def test_scan_nothing_found_points_to_doctor(capsys):
    with DxlEmulator({20: "XM430-W350"}) as emu:  # protocol 2.0 servos, 1.0 scan
        code, out, err = run(
            [
                "hw",
                "scan",
                "--port",
                emu.port,
                "--baud",
                "1000000",
                "--protocol",
                "1",
            ],
            capsys,
        )
    assert code == 1 and out == "" and "doctor" in err


def test_doctor_finds_protocol2(capsys):
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        code, out, _ = run(["hw", "doctor", "--port", emu.port], capsys)
    assert code == 0
    assert "57600 baud, protocol 2.0: 20 XM430-W350, 21 XM430-W350" in out
    assert "found: 2 servo(s) at 57600 baud on protocol 2.0" in out


def test_doctor_tries_protocol1_after_2(capsys):
    with DxlEmulator({1: "RX-28"}, protocol=1.0) as emu:
        code, out, _ = run(["hw", "doctor", "--port", emu.port, "--baud", "1000000"], capsys)
    assert code == 0
    assert "protocol 2.0: nothing" in out
    assert "found: 1 servo(s) at 1000000 baud on protocol 1.0" in out


def test_doctor_missing_port(capsys):
    code, out, _ = run(["hw", "doctor", "--port", "/dev/ihmkit-no-such-port"], capsys)
    assert code == 1 and "does not exist" in out and "fix:" in out


def test_doctor_busy_port_and_latency_advice():
    lines = []
    with DxlEmulator({20: "XM430-W350"}) as emu:
        handler = dxl.open_port_handler(emu.port, 57600, latency_ms=16, warn_latency=False)
        try:
            code = run_doctor(emu.port, out=lines.append, latency_reader=lambda port: 16)
        finally:
            handler.closePort()
    out = "\n".join(lines)
    assert code == 1
    assert "busy" in out
    assert "latency timer: 16 ms" in out and "latency_timer" in out


def test_doctor_nothing_found_gives_wiring_advice(capsys):
    with DxlEmulator({20: "XM430-W350"}) as emu:
        emu.drop_replies(10**6)
        code, out, _ = run(["hw", "doctor", "--port", emu.port, "--baud", "1000000"], capsys)
    assert code == 1 and "power" in out and "unique id" in out


def test_bus_and_scan_agree(capsys):
    with DxlEmulator({20: "XM430-W350"}) as emu:
        found = dxl.scan(emu.port, 1000000)
        motors = [MotorConfig(f"m{i}", i, model) for i, model in found.items()]
        with dxl.DynamixelBus.open(emu.port, 1000000, motors) as bus:
            assert bus.read_positions() == {"m20": 0.0}


def test_doctor_exits_non_zero_when_the_port_cannot_be_used(capsys):
    # issue 11: /dev/null exists but is no serial port: no servo answered, so exit 1
    code, out, _ = run(["hw", "doctor", "--port", "/dev/null", "--baud", "57600"], capsys)
    assert code == 1
    assert "cannot use the port" in out and "no servo answered" in out


def test_scan_reports_the_injected_latency_timer():
    lines, notes = [], []
    with DxlEmulator({20: "XM430-W350"}) as emu:
        code = dxl.cli.run_scan(
            emu.port, 1000000, out=lines.append, err=notes.append, latency_reader=lambda p: 16
        )
    assert code == 0 and lines == ["20 XM430-W350"]
    assert any("latency timer is 16 ms" in n for n in notes)


def test_scan_waits_through_the_injected_sleep():
    waits = []
    with DxlEmulator({1: "RX-28"}, protocol=1.0) as emu:
        found = dxl.scan(emu.port, 1000000, 1.0, ids=[1, 2], sleep=waits.append)
    assert found == {1: "RX-28"}
    assert waits == [0.05]  # the late-reply wait of the per-id sweep, and no other
