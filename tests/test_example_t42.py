"""examples/t42_servo.py, run as a user would: simulated, and its real path against the
Protocol 1.0 servo emulator (two RX-28s through DynamixelBus and dynamixel-sdk)."""

import importlib.util
import math
import sys
import threading
import time
from pathlib import Path

import pytest

from ihmkit.hw.interfaces import StampedPose
from ihmkit.hw.safety import read_run_log
from ihmkit.servo import PAPER_CAMERA
from ihmkit.sim import ActuatorState, t42_pinch_angle
from ihmkit.sim.plants import T42Plant

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RX_TICK = math.radians(300.0) / 1024.0


def load(monkeypatch):
    spec = importlib.util.spec_from_file_location("t42_servo", EXAMPLES / "t42_servo.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "t42_servo", module)
    spec.loader.exec_module(module)
    return module


class EmulatedCamera:
    """A camera seeing a T42 plant whose tendons the emulated servos pull: each frame
    reads the servos' present positions from the emulator (wall time)."""

    def __init__(self, emulator, ids=(1, 2)):
        self.emulator, self.ids = emulator, ids
        self.plant = T42Plant("cylinder-3cm", seed=1)
        self.lock = threading.Lock()
        self.closed = False

    def latest(self, max_age=None):
        with self.lock:
            q = [(self.emulator.register(i, "present_position") - 512) * RX_TICK for i in self.ids]
            act = ActuatorState(time.monotonic(), {"left": q[0], "right": q[1]}, {}, {}, {})
            self.plant.step(1.0 / 30.0, act)
            return StampedPose(self.plant.object_pose, time.monotonic())

    def close(self):
        self.closed = True


def test_t42_servo_simulated(tmp_path, monkeypatch, capsys):
    module = load(monkeypatch)
    log = tmp_path / "sim.jsonl"
    rc = module.main(["--log", str(log), "--set-points", "3", "--seed", "2"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "reached_all" in out and "3/3 reached" in out
    records = read_run_log(log, strict=True)
    assert any(r["event"] == "t42_gains" for r in records)


def test_t42_servo_real_path_on_the_protocol_1_emulator(tmp_path, monkeypatch, capsys):
    pytest.importorskip("dynamixel_sdk")
    from ihmkit.hw.dynamixel.emulator import DxlEmulator

    module = load(monkeypatch)
    start = 512 + round(t42_pinch_angle("cylinder-3cm") / RX_TICK)
    log = tmp_path / "real.jsonl"
    with DxlEmulator({1: "RX-28", 2: "RX-28"}, protocol=1.0, positions={1: start, 2: start}) as emu:
        camera = EmulatedCamera(emu)
        monkeypatch.setattr(module, "open_camera", lambda args: (camera, PAPER_CAMERA))
        argv = ["--real", "--servo-port", emu.port, "--camera", "0", "--intrinsics", "unused",
                "--log", str(log), "--set-points", "2", "--scale", "0.5"]  # fmt: skip
        rc = module.main(argv)
        packets = emu.packets_received
        goal = [emu.register(i, "goal_position") for i in (1, 2)]
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "2/2 reached" in out
    assert camera.closed
    assert packets > 100  # the whole episode went over the wire
    records = read_run_log(log, strict=True)
    gains = next(r for r in records if r["event"] == "t42_gains")
    assert 0.02 < gains["k_x"] < 0.06  # probed through the real driver and the emulator
    # the servos were left holding where the episode ended (not released)
    assert all(abs(g - start) < 200 for g in goal)
    assert any(r.get("policy") == "hold_position" for r in records if r["event"] == "safe_state")
