"""examples/gravity_pivot.py, simulated and on emulated hardware (board + camera video)."""

import math

import numpy as np
import pytest

from ihmkit.hw.safety import read_run_log
from ihmkit.smc import TABLE_II

from .test_examples import load

CONTACT = TABLE_II.contact_separation


def test_gravity_pivot_simulated(tmp_path, monkeypatch, capsys):
    module = load("gravity_pivot", monkeypatch)
    log = tmp_path / "run.jsonl"
    rc = module.main(["--tool", "tool1", "--seed", "5", "--log", str(log), "--duration", "4"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "outcome      completed" in out
    records = read_run_log(log, strict=True)
    (episode,) = [r for r in records if r["event"] == "episode"]
    assert episode["reason"] == "completed" and not episode["dropped"]
    assert any(r["event"] == "loop_end" and r["outcome"] == "ok" for r in records)


def test_gravity_pivot_needs_its_ports_for_a_real_run(monkeypatch, capsys):
    module = load("gravity_pivot", monkeypatch)
    with pytest.raises(SystemExit):
        module.main(["--real", "--board-port", "/dev/null"])
    assert "--real needs --camera, --intrinsics" in capsys.readouterr().err


def test_gravity_pivot_on_emulated_hardware(tmp_path, monkeypatch, capsys):
    """--real: SerialBoard on the board emulator's pty as the gripper, ArucoPoseSource on a
    video of a tool held at 30 deg. The tool cannot move (it is a video), so the loop
    must open the gripper toward d_max, as Eqs. (9)-(12) ask of a tool that lags."""
    pytest.importorskip("cv2")

    from ihmkit.hw import BoardEmulator

    from .hw.test_camera import MARKER, rot_z, write_camera_files

    hand_to_object = np.eye(4)
    hand_to_object[:3, :3] = rot_z(math.radians(60.0))  # marker 7 sits turned on the tool
    hand_to_object[:3, 3] = [0.03, 0.09, 0.0]
    video, calibration, extrinsics = write_camera_files(tmp_path, hand_to_object, 300)

    module = load("gravity_pivot", monkeypatch)
    log = tmp_path / "run.jsonl"
    d_min, d_max = CONTACT - 0.006, CONTACT - 0.0005
    with BoardEmulator(initial_separation=d_min, gripper_speed=0.02) as board:
        argv = [
            "--real", "--board-port", board.port, "--camera", str(video),
            "--intrinsics", str(calibration), "--camera-to-hand", str(extrinsics),
            "--marker-size", str(MARKER), "--marker-id", "7", "--log", str(log),
            "--duration", "1.0", "--max-pose-age", "1.0",
            "--d-min", str(d_min), "--d-max", str(d_max),
        ]  # fmt: skip
        rc = module.main(argv)
        final = board.separation
    out = capsys.readouterr().out
    assert rc == 0, out
    records = read_run_log(log, strict=True)
    ticks = [r for r in records if r["event"] == "tick"]
    assert len(ticks) > 20
    assert math.degrees(ticks[-1]["theta"]) == pytest.approx(30.0, abs=1.0)  # the marker's
    assert all(d_min <= r["command"] <= d_max for r in ticks)
    # the gripper opened through the real driver: d follows Eq. (12) toward u_d
    assert final > d_min + 0.003
    assert final <= d_max + 1e-9
