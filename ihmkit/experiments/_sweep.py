"""The sweep runner shared by every study: tasks on any executor, seeded, resumable.

A study is a list of tasks (plain dicts of labels and parameters, picklable) and a
module-level function ``run_one(task) -> dict`` that runs one episode and returns its
record. :func:`run_sweep` hands the tasks to any :class:`concurrent.futures.Executor`
(none: in this process; a local process pool for ``--jobs N``; Dask's
``Client.get_executor()`` for a cluster), shows progress on a terminal, returns the
records in task order whatever the order they finished in, and keeps every finished
record when a task fails (the failure becomes a record with ``reason="error"``) or the
user presses Ctrl-C (the pending tasks are cancelled and the result says so).

The same seed gives the same numbers whatever the executor, because every task carries
its own seed (:func:`task_seeds`) and no task shares state with another.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ihmkit.errors import ConfigurationError

__all__ = ["SweepResult", "run_sweep", "task_seeds", "summarize", "local_executor"]

Task = Mapping[str, Any]
Record = dict[str, Any]


@dataclass(frozen=True, slots=True)
class SweepResult:
    """What a sweep produced.

    Parameters
    ----------
    runs : list of dict
        One record per finished task, in task order (failed tasks included, as records
        with ``reason="error"`` and an ``error`` of ``{"type", "message"}``).
    interrupted : bool
        True when Ctrl-C stopped the sweep; ``runs`` then holds what had finished.
    not_run : int
        Tasks cancelled by the interrupt.
    """

    runs: list[Record] = field(default_factory=list)
    interrupted: bool = False
    not_run: int = 0

    @property
    def failed(self) -> int:
        """Number of tasks that raised."""
        return sum(1 for run in self.runs if run.get("reason") == "error")


def task_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent 32-bit seeds derived from ``seed`` (NumPy ``SeedSequence.spawn``).

    Task ``i`` gets the same seed whatever the executor, the number of jobs or the order
    in which tasks finish.
    """
    import numpy as np

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigurationError(f"seed must be a non-negative int, got {seed!r}")
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ConfigurationError(f"n must be a non-negative int, got {n!r}")
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def local_executor(jobs: int) -> cf.Executor | None:
    """A process pool of ``jobs`` workers, or None (run in this process) for ``jobs == 1``."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigurationError(f"jobs must be an int >= 1, got {jobs!r}")
    return None if jobs == 1 else cf.ProcessPoolExecutor(max_workers=jobs)


def _labels(task: Task) -> Record:
    return {k: v for k, v in task.items() if isinstance(v, str | int | float | bool)}


def _failure(task: Task, err: BaseException) -> Record:
    return {
        **_labels(task),
        "reached": False,
        "reason": "error",
        "error": {"type": type(err).__name__, "message": str(err)},
    }


class _Progress:
    """tqdm on a terminal when it is installed, a plain counter on stderr otherwise."""

    def __init__(self, total: int, desc: str, enabled: bool | None) -> None:
        if enabled is None:
            enabled = sys.stderr.isatty()
        self._bar = None
        self._enabled = enabled
        self._done = 0
        self._total = total
        self._desc = desc
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self._bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr)

    def update(self) -> None:
        self._done += 1
        if self._bar is not None:
            self._bar.update(1)
        elif self._enabled:
            print(f"\r{self._desc}: {self._done}/{self._total}", end="", file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self._enabled and self._total:
            print(file=sys.stderr)


def run_sweep(
    run_one: Callable[[Task], Record],
    tasks: Sequence[Task],
    *,
    executor: cf.Executor | None = None,
    progress: bool | None = None,
    desc: str = "runs",
) -> SweepResult:
    """Run ``run_one(task)`` for every task and collect the records in task order.

    Parameters
    ----------
    run_one : callable
        A module-level function (picklable) returning one record (a dict) per task.
    tasks : sequence of mapping
        Picklable task descriptions; each should carry its own ``seed``.
    executor : concurrent.futures.Executor, optional
        Where the tasks run; None runs them one by one in this process. The caller owns
        the executor (this function neither creates nor shuts it down).
    progress : bool, optional
        Show progress (tqdm if installed); by default only when stderr is a terminal.
    desc : str
        Progress label.

    Returns
    -------
    SweepResult
        The records of the finished tasks; a task that raised gives a record with
        ``reason="error"``. On Ctrl-C the pending tasks are cancelled and
        ``interrupted`` is set: nothing that finished is lost.
    """
    if not callable(run_one):
        raise ConfigurationError(f"run_one must be callable, got {run_one!r}")
    tasks = list(tasks)
    for i, task in enumerate(tasks):
        if not isinstance(task, Mapping):
            raise ConfigurationError(f"task {i} must be a mapping, got {type(task).__name__}")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise ConfigurationError(
            f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}"
        )
    done: dict[int, Record] = {}
    bar = _Progress(len(tasks), desc, progress)
    interrupted = False
    try:
        if executor is None:
            for i, task in enumerate(tasks):
                done[i] = _run_here(run_one, task)
                bar.update()
        else:
            futures = {executor.submit(run_one, task): i for i, task in enumerate(tasks)}
            try:
                for future in cf.as_completed(futures):
                    i = futures[future]
                    try:
                        done[i] = _checked(future.result(), tasks[i])
                    except Exception as err:  # one failed run never loses the others
                        done[i] = _failure(tasks[i], err)
                    bar.update()
            except KeyboardInterrupt:
                for future in futures:
                    future.cancel()
                raise
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    runs = [done[i] for i in sorted(done)]
    return SweepResult(runs, interrupted, len(tasks) - len(runs))


def _run_here(run_one: Callable[[Task], Record], task: Task) -> Record:
    try:
        return _checked(run_one(task), task)
    except Exception as err:  # one failed run never loses the others
        return _failure(task, err)


def _checked(record: Any, task: Task) -> Record:
    if not isinstance(record, Mapping):
        raise ConfigurationError(f"run_one must return a dict, got {type(record).__name__}")
    return dict(record)


def summarize(
    runs: Iterable[Mapping[str, Any]], by: str | Sequence[str], metrics: Sequence[str]
) -> dict[str, dict[str, list[float]]]:
    """Mean and standard deviation of each metric per group: ``{group: {metric: [m, s]}}``.

    Parameters
    ----------
    runs : iterable of mapping
        Run records.
    by : str or sequence of str
        The key (or keys, joined with ``/``) that names a record's group, e.g. ``"method"``.
    metrics : sequence of str
        Keys to summarise. Records without a finite value for a metric are left out of that
        metric (a failed run has no final error); a metric with no value gives NaN-free
        ``[None, None]``. The standard deviation is the population one (``ddof=0``), as
        the tables of the papers report it for few trials.
    """
    keys = (by,) if isinstance(by, str) else tuple(by)
    groups: dict[str, dict[str, list[float]]] = {}
    for run in runs:
        name = "/".join(str(run.get(k)) for k in keys)
        values = groups.setdefault(name, {m: [] for m in metrics})
        for m in metrics:
            v = run.get(m)
            if isinstance(v, bool):
                v = float(v)
            if isinstance(v, int | float) and math.isfinite(v):
                values[m].append(float(v))
    out: dict[str, dict[str, list[float]]] = {}
    for name, values in groups.items():
        out[name] = {}
        for m, vs in values.items():
            if not vs:
                out[name][m] = [None, None]
                continue
            mean = sum(vs) / len(vs)
            var = sum((v - mean) ** 2 for v in vs) / len(vs)
            out[name][m] = [mean, math.sqrt(var)]
    return out
