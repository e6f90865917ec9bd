import concurrent.futures as cf

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.experiments import run_sweep, summarize, task_seeds


def draw(task):
    """A seeded 'episode': its numbers depend on the task's seed alone."""
    if task.get("fail"):
        raise RuntimeError(f"run {task['i']} failed")
    rng = np.random.default_rng(task["seed"])
    return {"i": task["i"], "method": task["method"], "error_m": float(rng.normal())}


def _tasks(n, seed=7, fail=()):
    seeds = task_seeds(seed, n)
    return [
        {"i": i, "method": "ab"[i % 2], "seed": s, "fail": i in fail} for i, s in enumerate(seeds)
    ]


def test_task_seeds_are_distinct_and_reproducible():
    a, b = task_seeds(3, 50), task_seeds(3, 50)
    assert a == b and len(set(a)) == 50
    assert task_seeds(4, 50) != a
    assert task_seeds(3, 10) == a[:10]  # task i's seed does not depend on the sweep's size


@pytest.mark.parametrize("bad", [-1, 1.5, "1", True])
def test_task_seeds_reject_bad_seeds(bad):
    with pytest.raises(ConfigurationError, match="seed"):
        task_seeds(bad, 3)


def test_records_come_back_in_task_order_and_match_across_executors():
    tasks = _tasks(12)
    here = run_sweep(draw, tasks, progress=False)
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        procs = run_sweep(draw, tasks, executor=pool, progress=False)
    with cf.ThreadPoolExecutor(max_workers=3) as pool:
        threads = run_sweep(draw, tasks, executor=pool, progress=False)
    assert [r["i"] for r in here.runs] == list(range(12))
    assert here.runs == procs.runs == threads.runs
    expected = [float(np.random.default_rng(t["seed"]).normal()) for t in tasks]
    assert [r["error_m"] for r in here.runs] == expected


def test_dask_distributed_executor_gives_the_same_records():
    distributed = pytest.importorskip("distributed")
    tasks = _tasks(6)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2) as client:
        result = run_sweep(draw, tasks, executor=client.get_executor(), progress=False)
    assert result.runs == run_sweep(draw, tasks, progress=False).runs


@pytest.mark.parametrize("executor", [None, "threads"])
def test_a_failed_task_is_recorded_and_the_others_kept(executor):
    tasks = _tasks(5, fail={2})
    pool = cf.ThreadPoolExecutor(2) if executor else None
    try:
        result = run_sweep(draw, tasks, executor=pool, progress=False)
    finally:
        if pool is not None:
            pool.shutdown()
    assert len(result.runs) == 5 and result.failed == 1
    bad = result.runs[2]
    assert bad["reason"] == "error" and bad["reached"] is False
    assert bad["error"] == {"type": "RuntimeError", "message": "run 2 failed"}
    assert bad["i"] == 2 and bad["method"] == "a"  # the task's labels identify it
    assert all("error_m" in r for k, r in enumerate(result.runs) if k != 2)


def test_ctrl_c_keeps_the_finished_runs():
    calls = []

    def interrupt_third(task):
        calls.append(task["i"])
        if task["i"] == 2:
            raise KeyboardInterrupt
        return draw(task)

    result = run_sweep(interrupt_third, _tasks(6), progress=False)
    assert result.interrupted and result.not_run == 4
    assert [r["i"] for r in result.runs] == [0, 1]
    assert calls == [0, 1, 2]


def test_progress_is_shown_when_asked(capsys):
    run_sweep(draw, _tasks(3), progress=True, desc="vf")
    err = capsys.readouterr().err
    assert "vf" in err and "3/3" in err


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigurationError, match="callable"):
        run_sweep(42, [])
    with pytest.raises(ConfigurationError, match="task 0 must be a mapping"):
        run_sweep(draw, [(1, 2)])
    with pytest.raises(ConfigurationError, match="Executor"):
        run_sweep(draw, [], executor=object())


def test_summarize_gives_mean_and_population_std_per_group():
    runs = [
        {"method": "a", "error_m": 1.0, "reached": True},
        {"method": "a", "error_m": 3.0, "reached": False},
        {"method": "b", "error_m": float("nan"), "reached": True},
        {"method": "b", "reason": "error"},
    ]
    s = summarize(runs, "method", ["error_m", "reached"])
    assert s["a"]["error_m"] == [2.0, 1.0]
    assert s["a"]["reached"] == [0.5, 0.5]
    assert s["b"]["error_m"] == [None, None]  # no finite value: no NaN in the JSON
    assert s["b"]["reached"] == [1.0, 0.0]
