"""The sweep runner (SPEC §10, issue 7): tasks in-process, on a process pool, or on Ray.

A *task* is a JSON-serialisable dict (scene x method x parameters x seed). Its *key* is
a hash of its canonical JSON, so the same task always has the same key. ``run_tasks``
calls ``fn(task) -> dict`` for each task that has no line in ``out_dir/results.jsonl``
yet, and appends one line per finished task, atomically, from the parent process only
(:func:`safetygrid.io.append_jsonl`), so an interrupted sweep resumes where it stopped
and loses nothing that finished. When every task is done the file is rewritten in task
order, so the same sweep gives byte-identical ``results.jsonl`` on every back end.

Wall time: every run that has tasks to do also keeps ``out_dir/wall_time.json``, one
entry per run with the seconds it has spent so far (rewritten atomically after every
finished task), so :func:`sweep_wall_time` gives the wall time of the whole sweep over
all the runs that produced it, a resumed sweep included; a run killed mid-task loses
only the seconds since its last finished task. ``results.jsonl`` never holds times.

Determinism: ``fn`` must draw randomness only from seeds in its task (never from time,
process ids or global state); then results do not depend on the back end or the
number of workers. Keep wall-clock timings out of the returned dict (report them in
the experiment's summary instead).

Back ends
---------
``"local"``    in this process, in task order.
``"process"``  :class:`concurrent.futures.ProcessPoolExecutor` (``spawn`` start method,
               ``workers`` processes, default ``os.cpu_count()``); ``fn`` must be a
               module-level function.
``"ray"``      ``ray.init(address=address, num_cpus=workers)`` (a local Ray when
               ``address`` is None, or an existing cluster, e.g. ``"auto"`` or
               ``"ray://host:10001"``), one ``ray.remote`` task per task.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from safetygrid import InputError
from safetygrid.io import append_jsonl, atomic_write_text, read_jsonl

BACKENDS = ("local", "process", "ray")
RESULTS = "results.jsonl"
WALL_TIME = "wall_time.json"


class ExperimentInputError(InputError):
    """Bad experiment arguments (unknown back end, bad task list, ...)."""


def canonical_json(obj: Any) -> str:
    """Canonical JSON text of ``obj`` (sorted keys, no spaces) used for task keys."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def task_key(task: dict[str, Any]) -> str:
    """Stable key of a task: the first 16 hex digits of SHA-1 of its canonical JSON."""
    try:
        text = canonical_json(task)
    except (TypeError, ValueError) as exc:
        raise ExperimentInputError(f"task is not JSON-serialisable: {exc}") from None
    return hashlib.sha1(text.encode("utf-8")).hexdigest()[:16]


def load_results(out_dir: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Finished records in ``out_dir/results.jsonl`` by key (later lines win)."""
    return {r["key"]: r for r in read_jsonl(Path(out_dir) / RESULTS) if "key" in r}


def sweep_wall_time(out_dir: str | os.PathLike) -> float:
    """Seconds of wall time that all the runs of the sweep in ``out_dir`` spent on its
    tasks (``wall_time.json``; 0.0 when there is none)."""
    return float(sum(r.get("elapsed_s", 0.0) for r in _wall_runs(Path(out_dir))))


def _wall_runs(out_dir: Path) -> list[dict[str, Any]]:
    try:
        runs = json.loads((out_dir / WALL_TIME).read_text()).get("runs", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [r for r in runs if isinstance(r, dict)] if isinstance(runs, list) else []


class _WallClock:
    """This run's entry in ``wall_time.json``, updated as tasks finish."""

    def __init__(self, out_dir: Path, todo: int) -> None:
        self._time = time.perf_counter
        self.path = out_dir / WALL_TIME
        self.runs = _wall_runs(out_dir)
        self.me: dict[str, Any] = {"elapsed_s": 0.0, "tasks_done": 0, "tasks_todo": todo}
        self.runs.append(self.me)
        self.t0 = self._time()
        self.write()

    def write(self, finished: int = 0) -> None:
        self.me["elapsed_s"] = self._time() - self.t0
        self.me["tasks_done"] += finished
        atomic_write_text(self.path, json.dumps({"runs": self.runs}, indent=1) + "\n")


def _call(fn: Callable[[dict], dict], task: dict) -> dict:
    out = fn(task)
    if not isinstance(out, dict):
        raise TypeError(f"task function returned {type(out).__name__}, expected dict")
    return out


def _record(key: str, task: dict, result: dict) -> dict:
    return {"key": key, "task": task, "result": result}


def run_tasks(
    fn: Callable[[dict], dict],
    tasks: Sequence[dict[str, Any]] | Iterable[dict[str, Any]],
    out_dir: str | os.PathLike,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    desc: str = "tasks",
) -> list[dict[str, Any]]:
    """Run ``fn`` over ``tasks``, resuming from ``out_dir/results.jsonl``.

    Parameters
    ----------
    fn : callable
        ``fn(task) -> dict`` of JSON-serialisable results; module-level for the
        ``process`` and ``ray`` back ends.
    tasks : sequence of dict
        JSON-serialisable task descriptions; duplicates (same key) run once.
    out_dir : path-like
        Folder of ``results.jsonl`` (created when missing).
    backend : {"local", "process", "ray"}
    workers : int, optional
        Processes / Ray CPUs (default: all cores).
    address : str, optional
        Ray cluster address (``ray`` only); default starts a local Ray.
    progress : bool
        Show a tqdm progress bar (on stderr).

    Returns
    -------
    list of dict
        One record ``{"key", "task", "result"}`` per distinct task, in task order.

    Raises
    ------
    Exception
        Whatever ``fn`` raised; tasks finished before that are already saved.
    """
    if backend not in BACKENDS:
        raise ExperimentInputError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ExperimentInputError(f"workers: must be a positive integer, got {workers!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ordered: dict[str, dict] = {}
    for t in tasks:
        if not isinstance(t, dict):
            raise ExperimentInputError(f"tasks: each task must be a dict, got {type(t).__name__}")
        ordered.setdefault(task_key(t), t)
    done = load_results(out_dir)
    todo = [(k, t) for k, t in ordered.items() if k not in done]
    path = out_dir / RESULTS

    from tqdm import tqdm

    bar = tqdm(total=len(ordered), initial=len(ordered) - len(todo), desc=desc,
               disable=not progress, leave=False)
    clock = _WallClock(out_dir, len(todo)) if todo else None

    def finish(key: str, result: dict) -> None:
        rec = _record(key, ordered[key], result)
        append_jsonl(path, rec)
        done[key] = rec
        bar.update(1)
        clock.write(finished=1)

    try:
        if todo:
            if backend == "local":
                for k, t in todo:
                    finish(k, _call(fn, t))
            elif backend == "process":
                _run_process(fn, todo, workers, finish)
            else:
                _run_ray(fn, todo, workers, address, finish)
    finally:
        bar.close()
        if clock is not None:
            clock.write()
    # all finished: rewrite in task order so every back end leaves the same file
    if all(k in done for k in ordered):
        lines = [json.dumps(done[k], sort_keys=True) for k in ordered]
        extra = [json.dumps(r, sort_keys=True) for k, r in done.items() if k not in ordered]
        atomic_write_text(path, "".join(x + "\n" for x in lines + extra))
    return [done[k] for k in ordered]


def _run_process(fn, todo, workers, finish) -> None:
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=ctx) as ex:
        futures = {ex.submit(_call, fn, t): k for k, t in todo}
        try:
            for fut in cf.as_completed(futures):
                finish(futures[fut], fut.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _run_ray(fn, todo, workers, address, finish) -> None:
    try:
        import ray
    except ImportError:  # pragma: no cover (ray is a dev dependency)
        raise ExperimentInputError("backend ray: the 'ray' package is not installed "
                                   "(pip install 'safetymap[ray]')") from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:
            kwargs["address"] = address
        else:
            kwargs["num_cpus"] = workers or os.cpu_count() or 1
        ray.init(**kwargs)
        started = True
    try:
        remote = ray.remote(_call)
        refs = {remote.remote(fn, t): k for k, t in todo}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for r in ready:
                    finish(refs[r], ray.get(r))
        except BaseException:
            for r in pending:
                ray.cancel(r, force=True)
            raise
    finally:
        if started:
            ray.shutdown()
