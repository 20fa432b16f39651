"""Run a sweep: every point once, each finished point appended to the results file at once.

Execution backends:
- ``scheduler=None, workers=N >= 1``: a ``dask.distributed.LocalCluster`` of N single-threaded
  worker processes on this machine;
- ``scheduler="tcp://host:8786"``: the workers of a running Dask cluster (``dask scheduler`` /
  ``dask worker``; every worker needs dcmpc installed);
- ``workers=0``: in this process, one point after the other (no Dask; debugging and tests).

Points whose id is already in the results file (``resume=True``) are not run again, so a sweep
killed at any moment and resumed computes each point exactly once. The points are independent and
each result depends only on its params, so the canonical (sorted, timing-free) results are the
same for any number of workers and any completion order.
"""
from __future__ import annotations

import logging
import os
import re
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

from ..errors import ScenarioError
from ..fields import show
from ..input_limits import shorten
from .lock import folder_lock
from .store import ResultStore, point_id
from .tasks import TASKS, run_point


@dataclass
class Point:
    """One unit of work: ``task`` (a name of :data:`dcmpc.sweep.tasks.TASKS`) with JSON ``params``."""

    task: str
    params: Dict[str, Any]
    label: str = ""

    @property
    def id(self) -> str:
        return point_id(self.task, self.params)


@dataclass
class SweepResult:
    """Records by point id (``result`` and ``timing``), the ids in point order, counts, wall time."""

    records: Dict[str, Dict[str, Any]]
    order: List[str]
    computed: int
    skipped: int
    failed: List[str] = field(default_factory=list)
    wall_time_s: float = 0.0

    def result(self, point: Point) -> Optional[Dict[str, Any]]:
        rec = self.records.get(point.id)
        return rec.get("result") if rec else None


def _default_workers() -> int:
    return max(1, os.cpu_count() or 1)


#: hard bound on connecting to a ``--scheduler`` (also when it accepts and never answers) [s]
CONNECT_TIMEOUT_S = 10.0
_ADDRESS = re.compile(r"(?:(tcp|tls)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})")


def check_scheduler_address(address: Any) -> str:
    """A Dask scheduler address ``tcp://host:port`` (``tls://``, or ``host:port``); else ScenarioError."""
    text = address if isinstance(address, str) else None
    m = _ADDRESS.fullmatch(text.strip()) if text else None
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ScenarioError("scheduler", f"must be a Dask scheduler address tcp://host:port (port 1-65535), "
                            f"got {show(address)}")
    return text.strip() if m.group(1) else "tcp://" + text.strip()


def connect(address: str, timeout_s: float = CONNECT_TIMEOUT_S):
    """A ``dask.distributed.Client`` of the scheduler at ``address``, or ScenarioError within
    ``timeout_s`` (+ 1 s) naming the address, whatever the listener does (refuses, accepts and never
    answers, speaks another protocol)."""
    address = check_scheduler_address(address)  # before importing Dask (seconds): a typo fails at once
    from dask.distributed import Client

    box: Dict[str, Any] = {}

    def attempt() -> None:
        try:
            box["client"] = Client(address, timeout=f"{timeout_s}s")
        except BaseException as exc:  # noqa: BLE001 - reported below
            box["error"] = exc

    thread = threading.Thread(target=attempt, name="dcmpc-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 1.0)
    if "client" in box:
        return box["client"]
    error = box.get("error")
    if error is None:
        why = f"no answer within {timeout_s:g} s (is it a Dask scheduler?)"
    elif isinstance(error, OSError):  # refused, unreachable, timed out, closed by the peer
        why = f"{type(error).__name__}: {error}"
    else:  # the listener sent bytes that Dask could not decode (e.g. an HTTP server's reply)
        why = f"it answered, but not as a Dask scheduler ({type(error).__name__}: {error})"
    raise ScenarioError("scheduler", f"cannot reach the Dask scheduler at {address}: {shorten(why, 200)}")


class Backend:
    """Where points run: ``workers=0`` in this process, N local Dask worker processes (started on
    first use), or a running Dask ``scheduler`` (connected at construction, so that a bad address
    fails before anything is written). Close it (or use ``with``)."""

    def __init__(self, workers: Optional[int] = None, scheduler: Optional[str] = None):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                    or not 0 <= workers <= 256):
            raise ScenarioError("workers", f"must be an integer in [0, 256] (0: in-process), got {show(workers)}")
        if workers is not None and scheduler is not None:  # the scheduler's own workers run the points
            raise ScenarioError("workers", f"give workers or a scheduler, not both (got workers {workers} and "
                                f"scheduler {show(scheduler)})")
        self.workers = workers if workers is not None else _default_workers()
        self.scheduler = scheduler
        self._cluster = None
        self._client = connect(scheduler) if scheduler is not None else None

    @property
    def in_process(self) -> bool:
        return self.scheduler is None and self.workers == 0

    def client(self):
        if self._client is None:
            from dask.distributed import Client, LocalCluster

            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=":0", silence_logs=logging.CRITICAL)
            self._client = Client(self._cluster)
        return self._client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> "Backend":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def run_sweep(points: Sequence[Point], results_path: str, *, workers: Optional[int] = None,
              scheduler: Optional[str] = None, resume: bool = False,
              progress: Optional[Callable[[str], None]] = None,
              describe: Optional[Callable[[Point, Dict[str, Any]], str]] = None,
              backend: Optional[Backend] = None) -> SweepResult:
    """Run ``points`` (duplicates by id run once), appending each finished one to ``results_path``.

    Args:
        workers: local worker processes (default: the CPU count; 0: run in this process). Ignored
            with ``scheduler``.
        scheduler: address of a Dask scheduler (``tcp://host:8786``); connecting fails within
            :data:`CONNECT_TIMEOUT_S` (+ 1 s) before anything is written.
        resume: skip points already in ``results_path``; without it an existing non-empty file is
            an error (nothing computed is overwritten).
        progress: called with one line per finished point (e.g. print to stderr).
        describe: ``(point, result) -> str`` for the progress line (default: the point's label).
        backend: an open :class:`Backend` to use instead of ``workers``/``scheduler`` (several
            sweeps on one cluster).

    The results file's folder is locked (:func:`dcmpc.sweep.lock.folder_lock`) while the sweep runs.

    Raises:
        ScenarioError: bad ``workers``/``scheduler``, a scheduler that cannot be reached, an existing
            results file without resume, a damaged one, a folder in use by another run, or a write
            that failed (full disk). A point that raises is recorded as failed (not stored, so a
            resume retries it) and reported in ``SweepResult.failed``.
    """
    for p in points:
        if p.task not in TASKS and ":" not in p.task:
            raise ScenarioError("task", f"unknown sweep task {p.task!r} (one of: {', '.join(TASKS)}, or "
                                "'module:function')")
    own = backend is None
    backend = backend or Backend(workers, scheduler)  # a scheduler is reached (or refused) first
    try:
        folder = os.path.dirname(os.path.abspath(results_path))
        os.makedirs(folder, exist_ok=True)
        with folder_lock(folder):
            return _run(points, results_path, backend, resume, progress, describe)
    finally:
        if own:
            backend.close()


def _run(points, results_path, backend: Backend, resume, progress, describe) -> SweepResult:
    unique: Dict[str, Point] = {}
    for p in points:
        unique.setdefault(p.id, p)
    order = list(unique)
    start = time.perf_counter()
    store = ResultStore(results_path)
    done = store.open(resume)
    todo = [p for pid, p in unique.items() if pid not in done]
    state = {"n": 0, "failed": []}
    say = progress or (lambda line: None)
    total = len(todo)
    if resume and len(done):
        say(f"sweep: resuming, {sum(pid in done for pid in order)} of {len(order)} points already in {results_path}")

    def finished(p: Point, outcome: Any, error: Optional[BaseException]) -> None:
        state["n"] += 1
        elapsed = time.perf_counter() - start
        eta = elapsed / state["n"] * (total - state["n"])
        head = f"sweep: [{state['n']}/{total}]"
        if error is not None:
            state["failed"].append(p.id)
            say(f"{head} {p.label or p.id}: FAILED: {type(error).__name__}: {error}")
            return
        result, timing = outcome
        store.append({"id": p.id, "task": p.task, "params": p.params, "result": result, "timing": timing})
        text = describe(p, result) if describe else (p.label or p.id)
        say(f"{head} {text} ({timing['wall_time_s']:.1f} s; elapsed {elapsed:.0f} s, eta {eta:.0f} s)")

    try:
        if todo and backend.in_process:
            for p in todo:
                try:
                    outcome = run_point(p.task, p.params)
                except Exception as exc:  # noqa: BLE001 - recorded as a failed point
                    finished(p, None, exc)
                else:
                    finished(p, outcome, None)
        elif todo:
            _run_on_dask(todo, finished, backend.client())
    finally:
        store.close()
    records = dict(store.records)
    return SweepResult(records, order, computed=total - len(state["failed"]), skipped=len(order) - total,
                       failed=state["failed"], wall_time_s=time.perf_counter() - start)


def _run_on_dask(todo: Sequence[Point], finished, client) -> None:
    from dask.distributed import as_completed

    futures = {}
    try:
        for p in todo:
            fut = client.submit(run_point, p.task, p.params, key=f"{p.task}-{p.id}", pure=False)
            futures[fut.key] = (fut, p)
        for fut in as_completed([f for f, _ in futures.values()]):
            p = futures[fut.key][1]
            try:
                outcome = fut.result()
            except Exception as exc:  # noqa: BLE001 - a failing point, recorded as such
                finished(p, None, exc)
            else:
                finished(p, outcome, None)
    finally:
        for fut, _ in futures.values():  # a sweep stopped early (failed write, interrupt) leaves nothing running
            fut.cancel()


def progress_printer(stream=None) -> Callable[[str], None]:
    """A progress callback printing one line per call to ``stream`` (default stderr), flushed."""
    out = stream or sys.stderr

    def say(line: str) -> None:
        print(line, file=out, flush=True)

    return say
