import math

import numpy as np
import pytest
from scipy.optimize import minimize

from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.sim import ActuatorState, Plant
from ihmkit.sim.plants import T42_OBJECTS, T42Geometry, T42Plant

G = T42Geometry()


def act(q1, q2, t=0.0):
    return ActuatorState(t, {"left": q1, "right": q2}, {}, {}, {})


def grasped(name="cylinder-3cm", q=0.47, **kw):
    kw.setdefault("mismatch", 0.0)  # the nominal, symmetric hand
    plant = T42Plant(name, creep=0.0, servo_resolution=0.0, **kw)
    plant.step(0.0, act(q, q))
    return plant


def walk(plant, q_from, q_to, n=20):
    for k in range(1, n + 1):
        f = k / n
        plant.step(0.01, act(*(a + f * (b - a) for a, b in zip(q_from, q_to, strict=True))))


def pad_lines(joints):
    """Forward kinematics written out independently: each distal link's joint point,
    direction and the inward normal of its pad."""
    pl1, pl2, pr1, pr2 = joints
    bl1, br1 = math.pi / 2 - pl1, math.pi / 2 + pr1
    bl2, br2 = bl1 - pl2, br1 + pr2
    jl = np.array([G.proximal * math.cos(bl1), G.proximal * math.sin(bl1)])
    jr = np.array([G.palm + G.proximal * math.cos(br1), G.proximal * math.sin(br1)])
    el, er = np.array([math.cos(bl2), math.sin(bl2)]), np.array([math.cos(br2), math.sin(br2)])
    nl, nr = np.array([el[1], -el[0]]), np.array([-er[1], er[0]])
    return (jl, el, nl), (jr, er, nr)


def test_is_a_plant():
    assert isinstance(T42Plant(), Plant)
    assert T42Geometry().palm == pytest.approx(0.03556)
    assert set(T42_OBJECTS) == {
        "cylinder-2cm",
        "cylinder-3cm",
        "cylinder-4cm",
        "prism-2x4cm",
        "prism-3x5cm",
        "prism-4x6cm",
    }


@pytest.mark.parametrize("name", ["cylinder-2cm", "cylinder-3cm", "cylinder-4cm"])
def test_cylinder_touches_both_pads_and_tendons_hold(name):
    q = {"cylinder-2cm": 0.69, "cylinder-3cm": 0.47, "cylinder-4cm": 0.28}[name]
    plant = grasped(name, q)
    walk(plant, (q, q), (q + 0.2, q - 0.1))
    pose = plant.object_pose
    c = np.array([pose.x, pose.y])
    r = 0.5 * T42_OBJECTS[name].width + G.pad
    for j, e, n in pad_lines(plant.joints):
        assert (c - j) @ n == pytest.approx(r, abs=1e-9)  # centre R + pad off the pad line
        assert 0.0 <= (c - j) @ e <= G.distal  # contact on the pad
    pl1, pl2, pr1, pr2 = plant.joints
    assert G.r1 * pl1 + G.r2 * pl2 == pytest.approx(G.rho * (q + 0.2), abs=1e-12)
    assert G.r1 * pr1 + G.r2 * pr2 == pytest.approx(G.rho * (q - 0.1), abs=1e-12)


def test_equilibrium_is_the_energy_minimum():
    """An independent formulation: minimise the spring energy over all seven
    coordinates under tendon, contact and rolling constraints with SLSQP."""
    name, q = "cylinder-3cm", 0.47
    plant = grasped(name, q)
    start = plant.joints, plant.object_pose
    walk(plant, (q, q), (q + 0.15, q - 0.05))
    qa, qb = q + 0.15, q - 0.05
    R = 0.5 * T42_OBJECTS[name].width
    (j0l, e0l, _), (j0r, e0r, _) = pad_lines(start[0])
    c0 = np.array([start[1].x, start[1].y])
    s0l, s0r = (c0 - j0l) @ e0l, (c0 - j0r) @ e0r
    b0l, b0r = math.atan2(e0l[1], e0l[0]), math.atan2(e0r[1], e0r[0])

    def energy(z):
        r1, r2 = G.phi_rest
        return 0.5 * G.k1 * ((z[0] - r1) ** 2 + (z[2] - r1) ** 2) + 0.5 * G.k2 * (
            (z[1] - r2) ** 2 + (z[3] - r2) ** 2
        )

    def constraints(z):
        (jl, el, nl), (jr, er, nr) = pad_lines(z[:4])
        c = z[4:6]
        bl, br = math.atan2(el[1], el[0]), math.atan2(er[1], er[0])
        sl = s0l + R * ((z[6] - bl) - (0.0 - b0l))  # rolling, no slip
        sr = s0r - R * ((z[6] - br) - (0.0 - b0r))
        return np.concatenate(
            [
                [G.r1 * z[0] + G.r2 * z[1] - G.rho * qa, G.r1 * z[2] + G.r2 * z[3] - G.rho * qb],
                jl + sl * el + (R + G.pad) * nl - c,
                jr + sr * er + (R + G.pad) * nr - c,
            ]
        )

    z0 = np.array([*start[0], c0[0], c0[1], 0.0])
    sol = minimize(energy, z0, constraints={"type": "eq", "fun": constraints}, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    assert sol.success
    pose = plant.object_pose
    np.testing.assert_allclose(sol.x[4:7], [pose.x, pose.y, pose.theta], atol=2e-6)


def test_primitives_move_the_object_as_the_paper_says():
    q = 0.47
    base = grasped(q=q).object_pose
    assert base.x == pytest.approx(0.5 * G.palm)
    p1 = grasped(q=q)
    walk(p1, (q, q), (q + 0.1, q - 0.1))  # PMP1: q1 up, q2 down
    d1 = p1.object_pose
    assert d1.x - base.x > 0.003  # along +x (K_x about 39 mm/rad here) ...
    assert abs(d1.y - base.y) < 0.3 * (d1.x - base.x)  # ... mostly
    assert d1.theta > 0.02  # and turning (counter-clockwise in the hand frame)
    p2 = grasped(q=q)
    walk(p2, (q, q), (q + 0.1, q + 0.1))  # PMP2 closing: towards the palm, no turn on axis
    d2 = p2.object_pose
    assert d2.y - base.y < -0.002
    assert abs(d2.x - base.x) < 1e-9 and abs(d2.theta) < 1e-9
    # off the axis PMP2 turns the object, the opposite way on the other side
    turns = []
    for side in (1, -1):
        p = grasped(q=q)
        walk(p, (q, q), (q + 0.1 * side, q - 0.1 * side))
        before = p.object_pose.theta
        walk(p, (q + 0.1 * side, q - 0.1 * side), (q + 0.1 * side + 0.05, q - 0.1 * side + 0.05))
        turns.append(p.object_pose.theta - before)
    assert turns[0] * turns[1] < 0


def test_finger_mismatch_is_seeded_and_couples_the_primitives():
    q = 0.47
    moved = []
    for seed in (5, 5, 6):
        p = grasped(q=q, mismatch=0.1, seed=seed)
        x0 = p.object_pose.x
        walk(p, (q, q), (q + 0.15, q + 0.15))  # PMP2 only
        moved.append(p.object_pose.x - x0)
    assert moved[0] == moved[1] != moved[2]
    assert abs(moved[0]) > 1e-4  # a mismatched hand moves the object sideways too
    assert abs(moved[2]) > 1e-4


def test_cylinder_released_too_far_loses_the_grasp():
    q = 0.47
    plant = grasped(q=q)
    with pytest.raises(GraspLostError, match="stopped pressing"):
        walk(plant, (q, q), (q - 0.6, q - 0.6), n=60)
    assert plant.lost is not None
    frozen = plant.object_pose
    assert plant.step(0.01, act(q, q)) is None  # the object is gone: nothing moves
    assert plant.object_pose == frozen


def test_prism_flips_at_the_side_but_holds_in_the_centre():
    q = 0.47
    plant = grasped("prism-2x4cm", q)
    walk(plant, (q, q), (q + 0.05, q - 0.05))  # about 4 mm: holds
    assert plant.lost is None
    with pytest.raises(GraspLostError, match="flipped onto its corners"):
        walk(plant, (q + 0.05, q - 0.05), (q + 0.6, q - 0.6), n=100)
    cyl = grasped("cylinder-3cm", q)
    walk(cyl, (q, q), (q + 0.6, q - 0.6), n=100)  # the cylinder rolls on to there
    assert cyl.lost is None


def test_creep_is_seeded():
    poses = []
    for seed in (3, 3, 4):
        plant = T42Plant("cylinder-2cm", creep=2e-3, seed=seed, servo_resolution=0.0, mismatch=0.0)
        plant.step(0.0, act(0.69, 0.69))
        walk(plant, (0.69, 0.69), (0.69 + 0.3, 0.69 - 0.1))
        for _ in range(200):
            plant.step(0.01, act(0.99, 0.59))
        poses.append(plant.object_pose)
    assert poses[0] == poses[1]
    assert poses[0] != poses[2]


def test_bad_configuration():
    with pytest.raises(ConfigurationError, match="unknown T42 object"):
        T42Plant("sphere")
    with pytest.raises(ConfigurationError, match="needs servos"):
        T42Plant().step(0.0, ActuatorState(0.0, {"a": 0.0}, {}, {}, {}))
    with pytest.raises(ConfigurationError, match="first pinch"):
        T42Plant(creep=0.0, mismatch=0.0).step(0.0, act(-0.4, -0.4))


def test_a_fault_script_can_drop_the_object():
    plant = grasped()
    plant.lose("bumped")
    with pytest.raises(GraspLostError, match="bumped"):
        plant.step(0.01, act(0.47, 0.47))
    assert plant.lost == "bumped"


def test_a_joint_driven_past_its_stop_rests_on_it():
    """PMP1 far to the right opens the right finger's proximal joint onto its stop (the
    T42's joint range); the object is still held, and the equilibrium is the energy
    minimum with the stop's stiff spring (an independent SLSQP formulation)."""
    name, q = "cylinder-3cm", 0.47
    plant = grasped(name, q)
    start = plant.joints, plant.object_pose
    qa, qb = q + 0.5, q - 0.5
    walk(plant, (q, q), (qa, qb), n=25)
    assert plant.lost is None
    lo = G.proximal_limits[0]
    assert lo - 0.02 < plant.joints[2] < lo  # on the stop, pressed slightly into it
    assert plant.joints[0] > lo + 0.1  # the left finger's is not
    R = 0.5 * T42_OBJECTS[name].width
    (j0l, e0l, _), (j0r, e0r, _) = pad_lines(start[0])
    c0 = np.array([start[1].x, start[1].y])
    s0l, s0r = (c0 - j0l) @ e0l, (c0 - j0r) @ e0r
    b0l, b0r = math.atan2(e0l[1], e0l[0]), math.atan2(e0r[1], e0r[0])

    def energy(z):
        r1, r2 = G.phi_rest
        springs = 0.5 * G.k1 * ((z[0] - r1) ** 2 + (z[2] - r1) ** 2) + 0.5 * G.k2 * (
            (z[1] - r2) ** 2 + (z[3] - r2) ** 2
        )
        stops = 0.0
        for phi, (a, b) in zip(z[:4], [G.proximal_limits, G.distal_limits] * 2, strict=True):
            stops += 0.5 * G.stop_stiffness * (min(0.0, phi - a) ** 2 + max(0.0, phi - b) ** 2)
        return springs + stops

    def constraints(z):
        (jl, el, nl), (jr, er, nr) = pad_lines(z[:4])
        bl, br = math.atan2(el[1], el[0]), math.atan2(er[1], er[0])
        sl = s0l + R * ((z[6] - bl) - (0.0 - b0l))
        sr = s0r - R * ((z[6] - br) - (0.0 - b0r))
        return np.concatenate(
            [
                [G.r1 * z[0] + G.r2 * z[1] - G.rho * qa, G.r1 * z[2] + G.r2 * z[3] - G.rho * qb],
                jl + sl * el + (R + G.pad) * nl - z[4:6],
                jr + sr * er + (R + G.pad) * nr - z[4:6],
            ]
        )

    z0 = np.array([*start[0], c0[0], c0[1], 0.0])
    sol = minimize(energy, z0, constraints={"type": "eq", "fun": constraints}, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    assert sol.success
    pose = plant.object_pose
    np.testing.assert_allclose(sol.x[4:7], [pose.x, pose.y, pose.theta], atol=2e-6)
    # back towards the centre the joint leaves its stop again
    walk(plant, (qa, qb), (q + 0.1, q - 0.1), n=25)
    assert plant.joints[2] > lo + 0.01


def test_a_finger_forced_far_into_its_stop_jams():
    """Closing a wide prism drives both proximal joints onto their stops; squeezing on,
    the fingers press into them until they jam, reported as a lost grasp."""
    plant = grasped("prism-4x6cm", 0.274, geometry=T42Geometry(stop_give=0.05))
    walk(plant, (0.274, 0.274), (0.274 + 0.1, 0.274 + 0.1), n=5)
    assert G.proximal_limits[0] - 0.05 < plant.joints[0] < G.proximal_limits[0]
    assert plant.contact_forces[0] > 3.0  # squeezed much harder than the first pinch
    with pytest.raises(GraspLostError, match="past its stop"):
        walk(plant, (0.374, 0.374), (0.274 + 0.4, 0.274 + 0.4), n=20)
