"""Probing the PMP gains of a T42 through its devices (Eqs. 1-6 of the T42 paper)."""

from __future__ import annotations

import math

import numpy as np

from ihmkit.errors import StaleFeedbackError
from ihmkit.servo import PMPGains, estimate_pmp_gains

__all__ = ["probe_pmp_gains"]


def _mean_pose(pose_source, clock, sleep, duration: float, max_age: float, period: float):
    """Mean of the distinct poses seen over ``duration`` s: (x, y, theta)."""
    seen = {}
    end = clock() + duration
    while clock() < end:
        stamped = pose_source.latest(max_age)
        seen[stamped.stamp] = stamped.pose
        sleep(period)
    poses = np.array([[p.x, p.y, p.theta] for p in seen.values()])
    return poses.mean(axis=0)


def _first_pose(pose_source, clock, sleep, max_age: float, wait: float = 1.0) -> None:
    """Wait up to ``wait`` s for the camera's first fresh pose (StaleFeedbackError after)."""
    deadline = clock() + wait
    while True:
        try:
            pose_source.latest(max_age)
            return
        except StaleFeedbackError:
            if clock() >= deadline:
                raise
        sleep(1.0 / 30.0)


def probe_pmp_gains(
    bus,
    pose_source,
    *,
    clock,
    sleep,
    names: tuple[str, str] = ("left", "right"),
    pmp1: float = 0.2,
    pmp2: float = 0.12,
    symmetry_axis_x: float = 0.01778,
    settle: float = 0.5,
    average: float = 0.5,
    max_pose_age: float = 0.25,
) -> PMPGains:
    """Estimate the PMP gains from seven small probing motions, each measured by the
    camera (:func:`estimate_pmp_gains`): PMP1 out to one side of the symmetry axis, PMP2
    out (opening) and back there, PMP1 across to the other side, PMP2 out and back
    there, PMP1 back. PMP2 opens rather than closes because closing the tendons turns
    the proximal joints outward, towards their stops, where the gains change.

    The PMP2 probes are made off the symmetry axis, where the PMP2 rotation of Eq. (6)
    is observable: ``pmp1`` of 0.2 rad takes the object about 7 mm off it on the T42
    (``K_x`` about 38 mm/rad), twice the 4 mm within which the rotation drowns in
    camera noise, and short of where a proximal joint comes to rest on its stop. Probing
    on both sides cancels the rotation a PMP2 makes on the axis itself when the fingers
    differ, which Eq. (6) does not have and which would otherwise bias ``K_theta_y``.
    The servos must be in position mode with torque on; they end where they started.
    """
    start = bus.read_positions(list(names))
    q = np.array([start[names[0]], start[names[1]]], dtype=float)
    out, across = np.array([pmp1, -pmp1]), np.array([-2.0 * pmp1, 2.0 * pmp1])
    opening = np.array([-pmp2, -pmp2])
    moves = [out, opening, -opening, across, opening, -opening, out]
    period = 1.0 / 30.0
    dq, dpose, p = [], [], []
    before = _mean_pose(pose_source, clock, sleep, average, max_pose_age, period)
    for move in moves:
        q = q + move
        bus.write_goal_positions({names[0]: float(q[0]), names[1]: float(q[1])})
        sleep(settle)
        after = _mean_pose(pose_source, clock, sleep, average, max_pose_age, period)
        d = after - before
        d[2] = math.remainder(d[2], 2.0 * math.pi)
        dq.append(move)
        dpose.append(d)
        p.append(0.5 * (after[0] + before[0]) - symmetry_axis_x)
        before = after
    return estimate_pmp_gains(np.array(dq), np.array(dpose), np.array(p))
