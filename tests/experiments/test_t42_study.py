from ihmkit.experiments import task_seeds
from ihmkit.experiments._t42_study import SET_POINTS_XY, t42_tasks


def seeds(n):
    return task_seeds(7, n)


def test_the_study_has_the_papers_runs():
    objects = [
        "cylinder-2cm", "cylinder-3cm", "cylinder-4cm", "prism-2x4cm", "prism-3x5cm",
        "prism-4x6cm",
    ]  # fmt: skip
    tasks = t42_tasks(objects, ["regulation", "tracking", "adaptive"], seeds)
    cases = [(t["object"], t["case"], t["adaptive"]) for t in tasks]
    # (a) x-y with every object, x-theta and y-theta with the medium cylinder
    assert sum(c == "regulation-xy" for _, c, _ in cases) == 6
    assert ("cylinder-3cm", "regulation-x-theta", False) in cases
    assert ("cylinder-3cm", "regulation-y-theta", False) in cases
    # (b) medium cylinder: lines and circles at three places; prisms: circles
    track = [(o, c) for o, c, _ in cases if c.startswith("track-")]
    assert sum(o == "cylinder-3cm" for o, _ in track) == 6
    assert sum(o.startswith("prism") for o, _ in track) == 9
    # (c) three trials each way
    adaptive = [a for _, c, a in cases if c == "adaptive"]
    assert sorted(adaptive) == [False] * 3 + [True] * 3
    # paired trials: both laws on the same three hands; every other run its own seed
    pairs = {}
    for t in tasks:
        if t["case"] == "adaptive":
            pairs.setdefault(t["trial"], set()).add(t["seed"])
    assert all(len(s) == 1 for s in pairs.values()) and len(pairs) == 3
    assert len({t["seed"] for t in tasks}) == len(tasks) - 3
    assert len(SET_POINTS_XY) == 10 and SET_POINTS_XY[0] == (0, 0)


def test_seeds_do_not_depend_on_the_selection():
    a = t42_tasks(["cylinder-3cm"], ["adaptive"], seeds, trials=2)
    b = t42_tasks(["cylinder-3cm"], ["adaptive"], seeds, trials=2)
    assert a == b
