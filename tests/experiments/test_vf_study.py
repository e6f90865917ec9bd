"""The VF study: objects, the standard goals from the kinematics, tasks, executors."""

import concurrent.futures as cf

import pytest

from ihmkit.errors import ConfigurationError, ShapeError
from ihmkit.experiments import (
    DEFAULT_OBJECTS,
    VF_HANDS,
    object_from_spec,
    random_goals,
    run_sweep,
    run_vf_task,
    standard_goals,
    standard_start,
    vf_table,
    vf_tasks,
)
from ihmkit.kinematics import VFGrasp, VFHand, rotation_feasible
from ihmkit.servo import turn_location
from ihmkit.state import Finger


@pytest.mark.parametrize("hand", [VFHand(), *VF_HANDS.values()], ids=["default", *VF_HANDS])
@pytest.mark.parametrize("spec", DEFAULT_OBJECTS)
def test_standard_goals_follow_the_paper(spec, hand):
    grasp = VFGrasp(hand, object_from_spec(spec))
    start = standard_start(grasp)
    goals = standard_goals(grasp, start)
    n, k = grasp.n_faces, start.face
    assert [goals[g].face for g in ("goal-1", "goal-2", "goal-3", "goal-4")] == [
        k, (k - 1) % n, (k + 1) % n, (k - 2) % n,
    ]  # fmt: skip
    for g in goals.values():
        assert grasp.is_feasible(g, Finger.LEFT) and grasp.is_feasible(g, Finger.RIGHT)
    g1 = goals["goal-1"]
    assert abs(g1.d_left - start.d_left) + abs(g1.d_right - start.d_right) > 0.01
    # each object turns both ways from somewhere near the start (the servo's locations)
    for turn in ("cw", "ccw"):
        assert rotation_feasible(grasp, turn_location(grasp, start, turn), turn)


def test_object_specs():
    assert object_from_spec("rectangle:0.02x0.03").n_faces == 4
    assert object_from_spec("octagon:0.01").n_faces == 8
    assert object_from_spec("regular:7:0.01").n_faces == 7
    big = object_from_spec("square:0.025", 1.2)
    assert big.face_lengths == pytest.approx([0.03] * 4)
    for bad in ("circle:0.02", "square:abc", "rectangle:0.02"):
        with pytest.raises(ShapeError):
            object_from_spec(bad)


def test_tasks_share_a_seed_across_methods_only():
    tasks = vf_tasks(DEFAULT_OBJECTS[:2], seed=5)
    assert len(tasks) == 2 * 4 * 3
    by_goal = {}
    for t in tasks:
        by_goal.setdefault((t["object"], t["goal"]), set()).add(t["seed"])
    assert all(len(s) == 1 for s in by_goal.values())
    assert len({next(iter(s)) for s in by_goal.values()}) == len(by_goal)
    assert vf_tasks(DEFAULT_OBJECTS[:2], seed=5) == tasks
    assert len(vf_tasks(["square:0.025"], ["servo"], "random:3")) == 3
    assert len(vf_tasks(["square:0.025"], ["servo"], "goal-4", repeat=4)) == 4
    with pytest.raises(ConfigurationError):
        vf_tasks(["square:0.025"], ["teleop"])
    with pytest.raises(ConfigurationError):
        vf_tasks(["square:0.025"], goals="some")


def test_tasks_name_the_true_hand_and_the_planners():
    (t,) = vf_tasks(["square:0.025"], ["planner"], "goal-1")
    assert (t["hand"], t["planner_hand"]) == ("servoing", "planner")  # the lab's two
    (t,) = vf_tasks(["square:0.025"], ["planner"], "goal-1", hand="planner", planner_hand="same")
    assert (t["hand"], t["planner_hand"]) == ("planner", "planner")
    for bad in ({"hand": "t42"}, {"planner_hand": "lab"}, {"hand": "same"}):
        with pytest.raises(ConfigurationError, match="hand must be one of"):
            vf_tasks(["square:0.025"], ["planner"], "goal-1", **bad)
    assert VF_HANDS["servoing"].palm_width == pytest.approx(0.062)
    assert VF_HANDS["planner"].palm_width == pytest.approx(0.05)


def test_the_planner_told_the_other_hand_ends_further_from_the_goal():
    """The feedforward sends the planner hand's angles to the servoing hand: the same
    plan ends several mm further than when the planner is told the true hand."""
    runs = {
        told: run_vf_task(
            vf_tasks(["square:0.025"], ["planner"], "goal-2", seed=3, planner_hand=told)[0]
        )  # fmt: skip
        for told in ("same", "planner")
    }
    assert runs["same"]["planner_hand"] == "servoing" == runs["same"]["hand"]
    assert runs["planner"]["planner_hand"] == "planner"
    assert runs["planner"]["true_error_m"] > runs["same"]["true_error_m"] + 0.004


def test_only_the_planner_methods_are_told_the_planner_hand(monkeypatch):
    """The plant is the true hand whatever the planner is told; servo never sees the
    planner's hand; records carry the task's (true-hand) states."""
    import ihmkit.sim

    built = []
    real = ihmkit.sim.vf_sim_hand

    def spy(grasp, *args, **kwargs):
        built.append(grasp.hand)
        return real(grasp, *args, **kwargs)

    monkeypatch.setattr(ihmkit.sim, "vf_sim_hand", spy)
    runs = {}
    for told in ("planner", "same"):
        for t in vf_tasks(["square:0.025"], ["servo", "planner"], "goal-1", seed=4,
                          timeout=30.0, planner_hand=told):  # fmt: skip
            runs[told, t["method"]] = (t, run_vf_task(t))
    assert built == [VF_HANDS["servoing"]] * 4
    (_, servo), (_, servo_same) = runs["planner", "servo"], runs["same", "servo"]
    assert servo == servo_same and servo["planner_hand"] is None
    task, planner = runs["planner", "planner"]
    assert planner["start_state"] == task["start_state"]
    assert planner["goal_state"] == task["goal_state"]
    # the planner measured the start with the other hand's model: another finger state
    assert planner["model_start_state"] != runs["same", "planner"][1]["model_start_state"]
    bad = dict(task, planner_hand="lab")
    with pytest.raises(ConfigurationError, match="hand must be one of"):
        run_vf_task(bad)
    with pytest.raises(ConfigurationError, match="hand must be one of"):
        run_vf_task({k: v for k, v in task.items() if k != "hand"})


@pytest.mark.parametrize("hand", ["planner", "servoing"])
def test_random_goals_are_seeded_and_feasible(hand):
    grasp = VFGrasp(VF_HANDS[hand], object_from_spec("square:0.025"))
    a, b = random_goals(grasp, 5, 1), random_goals(grasp, 5, 1)
    assert a == b and a != random_goals(grasp, 5, 2)
    assert all(grasp.is_feasible(g) for g in a)


def _small_tasks():
    return vf_tasks(["square:0.025"], ["servo", "hybrid"], "goal-1", seed=3, timeout=4.0)


def test_sweep_gives_the_same_numbers_whatever_the_executor():
    tasks = _small_tasks()
    here = run_sweep(run_vf_task, tasks).runs
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        threads = run_sweep(run_vf_task, tasks, executor=pool).runs
    assert here == threads
    assert [r["method"] for r in here] == ["servo", "hybrid"]
    for r in here:
        assert r["reason"] in ("reached", "timeout")
        for key in ("object", "goal", "method", "reached", "reason", "error_m", "switches",
                    "path_length_m", "time_s", "true_error_m"):  # fmt: skip
            assert key in r


def test_sweep_on_dask_distributed_gives_the_same_numbers():
    distributed = pytest.importorskip("distributed")
    tasks = _small_tasks()[:1]
    here = run_sweep(run_vf_task, tasks).runs
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1) as client:
        remote = run_sweep(run_vf_task, tasks, executor=client.get_executor()).runs
    assert remote == here


def test_table_is_shaped_like_the_papers():
    runs = [
        {"method": "servo", "error_m": 0.004, "switches": 6, "path_length_m": 0.28,
         "time_s": 30.0, "reached": True, "replans": 0, "true_error_m": 0.004},
        {"method": "servo", "error_m": 0.002, "switches": 4, "path_length_m": 0.26,
         "time_s": 28.0, "reached": False, "replans": 0, "true_error_m": 0.002},
    ]  # fmt: skip
    text = vf_table(runs)
    assert "Visual Servoing" in text and "0.30 ± 0.10" in text and "5.00 ± 1.00" in text
    assert "50 %" in text and "27.00 ± 1.00" in text
