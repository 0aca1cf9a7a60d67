"""Sweeps: the runs of a sweep file (runner.sweep_spec), on all cores or on Ray, streamed into one table.

One run is a pure function of its scenario (`run_one`): it allocates its own ports and stops its own
children (the process backend) or runs in this process's loop (in-process). Without an address the runs
go to a local process pool (all cores by default: no extra dependency, it starts in milliseconds); with
one (--address, or RAY_ADDRESS) they are Ray tasks (runner.sweep_ray), the same function either way.
Every finished run is appended to DIR/runs.jsonl at once (a crashed one with its reason), DIR/runs.csv and
DIR/runs.parquet are written again from it (runner.sweep_table), and a sweep started again over the same
DIR skips the runs it has.
"""

from __future__ import annotations

import collections
import concurrent.futures
import math
import os
import time
import traceback
from collections.abc import Callable, Generator, Iterable, Iterator
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from runner.scenario import Scenario
from runner.sweep_progress import LineProgress, Progress
from runner.sweep_spec import Sweep, SweepError, SweepRun, load_sweep, parse_sweep, wind_text_parts
from runner.sweep_table import append_row, end_torn_line, flat_statistics, read_rows, write_tables
from sailcommon.angles import wrap_pi
from sailcommon.threads import one_blas_thread_from_now

__all__ = ["SweepError", "Sweep", "SweepRun", "load_sweep", "parse_sweep", "run_sweep", "run_one"]

_TABLE_EVERY_S = 2.0
"""runs.csv and runs.parquet are written again at most this often while runs stream in (and at the end), and
less often when writing them takes long (a big table); runs.jsonl gets every row at once"""
_UNLIMITED = 1 << 30


def run_one(scenario: Scenario, in_process: bool) -> dict[str, Any]:
    """One run, its metrics (runner.metrics.summarise). The process backend starts its own sitl and
    autopilot on free loopback ports and stops them, whatever happens."""
    from runner.metrics import summarise

    if in_process:
        from runner.in_process import run_in_process

        record = run_in_process(scenario, planners=_planners())
    else:
        from runner.processes import run_processes

        record = run_processes(scenario)
    return summarise(scenario, record)


_PLANNERS: Any = None


def _planners() -> Any:
    """One PlannerCache per worker process (CasADi set-up takes a second; runs reuse it)."""
    global _PLANNERS
    if _PLANNERS is None:
        from runner.in_process import PlannerCache

        _PLANNERS = PlannerCache()
    return _PLANNERS


def _task(job: tuple[Callable[[Scenario, bool], dict[str, Any]], SweepRun, bool]) -> dict[str, Any]:
    """In a worker: the run's row; a run that raises is a row too, with its reason."""
    task, run, in_process = job
    _one_thread_per_run()
    started = time.perf_counter()
    row = _row_start(run)
    try:
        result = task(run.scenario, in_process)
        row |= {"status": "ok", "reason": ""} | result | flat_statistics(result)
    except (Exception, SystemExit) as err:  # a crashed run is recorded and the sweep goes on (argparse exits)
        last = traceback.extract_tb(err.__traceback__)[-1:] if err.__traceback__ else []
        where = f" at {Path(last[0].filename).name}:{last[0].lineno}" if last else ""
        row |= {"status": "crashed", "reason": f"{type(err).__name__}: {err}{where}"}
    row["wall_s"] = round(time.perf_counter() - started, 3)
    return row


def _one_thread_per_run() -> None:
    """A worker is one run on one core: BLAS pools of their own would compete with the other workers
    (sailcommon.threads: measured with benchmarks/sweep.py, paper A, in-process, 2 workers, 0.81-0.97 of
    linear scaling with them, 1.03-1.07 without); the sitl and autopilot it starts read the variables."""
    one_blas_thread_from_now()


def _row_start(run: SweepRun) -> dict[str, Any]:
    """What every row has, a crashed run's too: its name, its axes, its planner and seed."""
    scenario = run.scenario
    return {
        "run_id": run.run_id,
        "scenario_sha": run.fingerprint,
        "planner": scenario.planner,
        "seed": scenario.environment.seed,
        **dict(run.values),
        "target_twa_deg": _target_twa_deg(scenario),
    }


def _target_twa_deg(scenario: Scenario) -> float | None:
    """The true wind angle of the target from the start: 0 dead upwind, 180 dead downwind."""
    if not scenario.waypoints_xy_m:
        return None
    (x, y), (gx, gy) = scenario.start_xy_m, scenario.waypoints_xy_m[-1]
    _, toward_deg = wind_text_parts(scenario.environment.wind)
    bearing = math.atan2(gy - y, gx - x)
    return round(abs(math.degrees(wrap_pi(bearing - math.radians(toward_deg + 180.0)))), 3)


def run_sweep(
    sweep: Sweep,
    out: Path,
    *,
    workers: int | None = None,
    in_process: bool = False,
    only: Iterable[str] = (),
    address: str | None = None,
    task: Callable[[Scenario, bool], dict[str, Any]] = run_one,
    report: Callable[[str], None] | None = None,
    progress: Progress | None = None,
) -> list[dict[str, Any]]:
    """Every run of the sweep not yet in out/runs.jsonl (of those named in `only`, if any, run again
    whether there or not); the rows of all runs, those found and those made.

    address: None for a local pool of `workers` processes (all cores by default), or a Ray address
    ("local", "auto", HOST:PORT, ray://HOST:PORT), where `workers` caps the runs in flight (default: as
    many as the cluster takes). task: what one run is (tests give their own). report: where progress
    lines go (stderr by default), unless a `progress` is given."""
    out.mkdir(parents=True, exist_ok=True)
    store = out / "runs.jsonl"
    chosen = set(only)
    known = {run.run_id for run in sweep.runs}
    unknown = chosen - known
    if unknown:
        raise SweepError(f"{sweep.source}: no run {sorted(unknown)[0]!r} in this sweep")
    end_torn_line(store)
    fingerprints = {run.run_id: run.fingerprint for run in sweep.runs}
    found = {row["run_id"]: row for row in read_rows(store) if row["run_id"] in known}  # the last of each
    stale = {run_id for run_id, row in found.items() if row.get("scenario_sha") != fingerprints[run_id]}
    succeeded = {run_id for run_id, row in found.items() if row.get("status") == "ok"}
    done = succeeded - stale  # crashed runs run again, and those of a scenario changed since (the base, [params])
    todo = [run for run in sweep.runs if (run.run_id in chosen if chosen else run.run_id not in done)]
    todo_ids = {run.run_id for run in todo}
    # The table is this sweep's: rows of a scenario changed since are left out (they stay in the log).
    rows = [row for run_id, row in found.items() if run_id not in todo_ids and run_id not in stale]
    axes = [name for name, _ in sweep.axes]
    shown = progress or LineProgress(report)
    backend = f"Ray at {address}" if address else f"{workers or os.cpu_count() or 1} local workers"
    shown.start(
        total=len(sweep.runs),
        found=len(done),
        stale=len(stale & succeeded),
        todo=len(todo),
        store=store,
        backend=backend,
    )
    started, failed, written_at, writing_s = time.perf_counter(), 0, -math.inf, 0.0
    stream = _stream(todo, task, in_process, workers, address)
    try:
        for finished, row in enumerate(stream, 1):
            failed += row["status"] != "ok"
            rows.append(row)
            append_row(store, row)
            now = time.perf_counter()
            if now - written_at >= max(_TABLE_EVERY_S, 10.0 * writing_s):  # a big table: at most a tenth of the time
                write_tables(out, rows, axes)
                written_at, writing_s = time.perf_counter(), time.perf_counter() - now
            left_s = (now - started) / finished * (len(todo) - finished)
            shown.update(finished=finished, failed=failed, left_s=left_s, row=row)
    finally:
        # An interrupt may come between rows, outside the stream: closing it stops the workers now, not
        # whenever the stream would be collected.
        stream.close()
        write_tables(out, rows, axes)  # what has finished, even when interrupted
        shown.close()
    return rows


class _LocalPool:
    """The local process pool. A run that kills its worker (a native crash, the out-of-memory killer)
    breaks the whole pool: the runs then in it are run again each in a worker of its own (as many at once
    as the pool has workers), so that only the one that kills its own worker is recorded as crashed, and
    the sweep goes on in a new pool."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = self._new(workers)
        self._alone: list[concurrent.futures.ProcessPoolExecutor] = []
        """the one-worker pools of a recovery under way"""

    @staticmethod
    def _new(workers: int) -> concurrent.futures.ProcessPoolExecutor:
        return concurrent.futures.ProcessPoolExecutor(max_workers=workers, initializer=_worker_start)

    def submit(self, job: Any) -> Future[dict[str, Any]]:
        return self._pool.submit(_task, job)

    def each_alone(self, runs: list[SweepRun], job: Callable[[SweepRun], Any]) -> Iterator[dict[str, Any]]:
        """The runs' rows, each run in a one-worker pool of its own."""

        def alone(run: SweepRun) -> dict[str, Any]:
            pool = self._new(1)
            self._alone.append(pool)
            try:
                return pool.submit(_task, job(run)).result()
            except BrokenProcessPool as err:
                return _worker_died(run, err)
            finally:
                pool.shutdown(wait=True)

        threads = concurrent.futures.ThreadPoolExecutor(max_workers=self.workers)
        try:
            futures = [threads.submit(alone, run) for run in runs]
            yield from (future.result() for future in concurrent.futures.as_completed(futures))
        except BaseException:  # interrupted: the one-worker pools stopped now, not waited for
            threads.shutdown(wait=False, cancel_futures=True)
            self.terminate()
            raise
        threads.shutdown(wait=True)
        self._alone.clear()

    def renew(self) -> None:
        self.terminate()
        self._pool = self._new(self.workers)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def terminate(self) -> None:
        """Now: the queued runs cancelled, the running ones' workers stopped (their children die with them)."""
        for pool in [self._pool, *self._alone]:
            processes = list((getattr(pool, "_processes", None) or {}).values())  # no public way before 3.14
            pool.shutdown(wait=False, cancel_futures=True)  # (which forgets the processes: taken before)
            for process in processes:
                process.terminate()


def _worker_start() -> None:
    """In each local worker: die with the sweep (a SIGTERM or kill -9 of it must not leave workers, nor the
    sitl and autopilot they started, running)."""
    import signal

    # Forked from the command, a worker has its SIGINT/SIGTERM handler, which turns a SIGTERM into a
    # KeyboardInterrupt that the pool's loop catches and goes on from, and then ignores SIGTERM: back to
    # the defaults, and Ctrl-C (sent to the whole group) left to the command, which stops the workers.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        pass


@contextmanager
def _backend(address: str | None, workers: int | None) -> Iterator[tuple[Callable[[Any], Future[Any]], Any, int]]:
    """(submit(job) -> the future of _task(job), the local pool or None, how many runs to keep in flight)."""
    if address is None:
        pool = _LocalPool(max(1, workers or os.cpu_count() or 1))
        try:
            yield pool.submit, pool, 2 * pool.workers  # a few queued, so a broken pool has few to run again
        except BaseException:  # Ctrl-C, SIGTERM, the consumer gone: stop now, not after the queue
            pool.terminate()
            raise
        pool.close()
    else:
        from runner.sweep_ray import RayError, ray_submitter

        try:
            with ray_submitter(address, workers=workers, job=_task) as submit:
                yield submit, None, max(1, workers) if workers else _UNLIMITED
        except RayError as err:
            raise SweepError(str(err)) from None


def _stream(
    todo: list[SweepRun],
    task: Callable[[Scenario, bool], dict[str, Any]],
    in_process: bool,
    workers: int | None,
    address: str | None,
) -> Generator[dict[str, Any], None, None]:
    """Rows as runs finish. A run whose worker died is a crashed row like one that raised (on Ray once
    Ray's own retries are spent; on the local pool once it has killed a worker of its own)."""
    pending = collections.deque(todo)
    flying: dict[Future[dict[str, Any]], SweepRun] = {}

    def job(run: SweepRun) -> tuple[Any, ...]:
        return (task, run, in_process)

    with _backend(address, workers) as (submit, pool, window):

        def launch(count: int) -> bool:
            """Up to `count` more runs in flight; False if the pool broke under a submit."""
            while pending and count > 0:
                try:
                    future = submit(job(pending[0]))
                except BrokenProcessPool:
                    return False
                flying[future] = pending.popleft()
                count -= 1
            return True

        intact = launch(window)
        while flying or not intact:
            broken, finished = [], 0
            if flying:
                done, _ = concurrent.futures.wait(flying, return_when=concurrent.futures.FIRST_COMPLETED)
                for future in done:
                    run = flying.pop(future)
                    finished += 1
                    try:
                        yield future.result()
                    except BrokenProcessPool:
                        broken.append(run)
                    except Exception as err:  # the worker, not the run: Ray's WorkerCrashedError
                        yield _worker_died(run, err)
            if (broken or not intact) and pool is not None:
                broken += flying.values()  # the pool is gone: whatever was in it is lost
                flying.clear()
                pool.renew()
                yield from pool.each_alone(broken, job)
                intact = launch(window)
            else:
                intact = launch(finished)


def _worker_died(run: SweepRun, err: BaseException) -> dict[str, Any]:
    said = (str(err).strip().splitlines() or [""])[0]  # Ray's own explanation goes on for lines
    return _row_start(run) | {"status": "crashed", "reason": f"the worker died: {type(err).__name__}: {said}"}
