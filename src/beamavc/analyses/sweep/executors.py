"""Running a sweep: serially, on a local process pool or on a Dask cluster."""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from itertools import repeat
from pathlib import Path

import numpy as np

from ..._display import displayed
from ..._pool import pool_map, pool_of, shutdown_pools
from .evaluate import run_chunk
from .schema import Sweep
from .store import csv_text, lock_output, read_done, row_columns

__all__ = ["EXECUTORS", "SweepResult", "pool_map", "pool_of", "run_sweep", "shutdown_pools"]

def _sweepresult_summary(r) -> list:
    return [
        ("points", len(r.rows)),
        ("computed", r.computed),
        ("elapsed_s", r.elapsed),
        ("workers", r.workers),
    ]


@displayed(_sweepresult_summary, frame=lambda r: r.rows)
@dataclass(frozen=True, eq=False)
class SweepResult:
    """Rows of a finished sweep (sorted by point) and how the run went.

    Attributes
    ----------
    sweep : Sweep
    rows : list of dict
        One tidy record per point (columns :attr:`Sweep.columns`).
    computed : int
        Points computed in this run (the rest were resumed from the file).
    elapsed : float
        Wall time of this run [s].
    workers : int
        Workers used: processes, threads or Dask workers (0 = serially in this
        process).
    executor : str
        How the points ran: 'serial', 'processes', 'threads' or 'dask'.
    """

    sweep: Sweep
    rows: list
    computed: int
    elapsed: float
    workers: int
    executor: str = "processes"

    @property
    def points_per_second(self) -> float:
        return self.computed / self.elapsed if self.elapsed > 0 else math.inf

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r.get("status") != "ok")

    def column(self, name: str) -> np.ndarray:
        """One column as a float array (None -> NaN)."""
        return np.array([r.get(name) for r in self.rows], dtype=float)   # None -> nan

    def to_dict(self) -> dict:
        return {"sweep_id": self.sweep.sweep_id, "study": self.sweep.study,
                "n_points": self.sweep.n_points, "computed": self.computed,
                "failed": self.failed, "elapsed_s": self.elapsed, "workers": self.workers,
                "parameters": list(self.sweep.parameters), "outputs": list(self.sweep.outputs),
                "rows": self.rows}

    #: the former name of :meth:`to_dict` (kept)
    as_dict = to_dict

    def plot(self, x: str | None = None, y: str | None = None, color: str | None = None,
             ax=None):
        """Output ``y`` against parameter ``x`` (defaults: first of each)."""
        from ...plots.studies import plot_sweep

        params = self.sweep.parameters
        x = x or params[0]
        y = y or ("min_damping" if self.sweep.study == "stability" else self.sweep.outputs[0])
        if color is None and len(self.sweep.grid) > 1:
            color = self.sweep.grid[1][0]
        ok = [r for r in self.rows if r.get("status") == "ok"]
        return plot_sweep(ok, x, y, color=color, ax=ax)


def _batch_key(point) -> tuple:
    """Sort key of a point: its overrides except the controller gain, then the index."""
    index, overrides = point
    return (tuple(sorted((k, repr(v)) for k, v in overrides.items()
                         if k != "controller.gain")), index)


def batch_order(sweep: Sweep, pending: list[int]) -> list[tuple[int, dict]]:
    """The points ``pending``, those that differ only in the controller gain next to each
    other (a chunk then holds whole batches of one loop; rows are sorted at the end).

    A grid axis ``controller.gain`` (not drawn at random) is ordered arithmetically:
    by the point number with the gain's digit removed, then by the gain; otherwise
    by the overrides' values.
    """
    gain = "controller.gain"
    paths = [p for p, _ in sweep.grid]
    if gain not in paths or gain in (p for p, _ in sweep.random) or not pending:
        return sorted(sweep.points(pending), key=_batch_key)
    k = paths.index(gain)
    idx = np.asarray(pending, dtype=np.int64)
    digits, _ = sweep.grid_digits(idx)
    stride = math.prod(len(v) for _, v in sweep.grid[k + 1:]) * sweep.samples
    order = np.lexsort((digits[k], idx - digits[k] * stride))
    return sweep.points(idx[order].tolist())


#: executors of :func:`run_sweep`
EXECUTORS = ("auto", "processes", "threads")

#: pending points from which 'auto' runs a stability sweep on 2+ worker processes instead
#: of threads: threads run only the stacked eigenvalues in parallel (the Python part of a
#: point holds the GIL), processes all of it, after ~0.5 s of start-up each (2 shared
#: cores: 100,000 points 2.5 s on processes against 3.5-4.9 s on threads, 20,000 points
#: 1.0-1.7 s on threads against 1.7-3.3 s on processes)
PROCESS_POINTS = 50_000


def _chunks(points: list, size: int) -> list[list]:
    return [points[i:i + size] for i in range(0, len(points), size)]


def run_sweep(sweep: Sweep, output: str | os.PathLike | None = None, workers: int | None = None,
              scheduler=None, chunk_size: int | None = None, restart: bool = False,
              progress: Callable[[int, int, float], None] | None = None,
              executor: str = "auto") -> SweepResult:
    """Evaluate every point of ``sweep``, in parallel, appending rows to ``output``.

    Parameters
    ----------
    sweep : Sweep
    output : path, optional
        CSV file; rows are appended as chunks finish (a killed run keeps what
        finished). If it exists and holds this sweep, finished points are
        skipped (resume); ``restart=True`` starts it over.
    workers : int, optional
        Local workers (default: every core); 0 runs the points serially in this
        process instead. See ``executor``.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead: a scheduler address
        (``"tcp://host:8786"``) or a client (needs ``beamavc[dask]``).
    chunk_size : int, optional
        Points per task (default: about 16 tasks per worker process, <= 1000
        points; 4 per thread, <= 5000 points).
    progress : callable(done, total, elapsed_s), optional
        Called after every finished chunk (the CLI draws a progress line).
    executor : {'auto', 'processes', 'threads'}
        How ``workers`` run locally. 'processes': fresh interpreters with one
        BLAS thread each (a multi-threaded BLAS on these small matrices can be
        25x slower on a busy machine); their start-up (~0.3-1 s) is paid per
        call. 'threads': threads of this process, sharing its models and loops;
        worth it when the work is in LAPACK and large numpy loops, which release
        the GIL: the batched stability study (its Python part runs one thread
        at a time). 'auto' (default): processes, except threads for study
        'stability' on one worker or below :data:`PROCESS_POINTS` pending points
        (there the workers' start-up outweighs running the Python part of each
        point in parallel). The rows are the same whichever runs them.

    Returns
    -------
    SweepResult
    """

    t0 = time.perf_counter()
    rows: list[dict] = []
    done: set[int] = set()
    if output is not None and not str(output).strip():
        raise ValueError("output must name a CSV file, got an empty string")
    path = Path(output) if output is not None else None
    release = lock_output(path) if path is not None else (lambda: None)
    try:
        return _run_locked(sweep, path, rows, done, workers, scheduler, chunk_size, restart,
                           progress, t0, executor)
    finally:
        release()


def _run_locked(sweep, path, rows, done, workers, scheduler, chunk_size, restart, progress,
                t0, executor) -> SweepResult:
    from ..._validation import check_choice, check_int

    executor = check_choice("executor", executor, EXECUTORS)

    if path is not None and path.is_dir():
        raise ValueError(f"output {str(path)!r} is a folder, expected a CSV file")
    if path is not None and path.exists() and not restart:
        rows, done = read_done(path, sweep)
    pending = [i for i in range(sweep.n_points) if i not in done]
    if workers is None:
        workers = os.cpu_count() or 1
    workers = check_int("workers", workers, 0)
    if executor == "auto":
        executor = "threads" if sweep.study == "stability" and (
            workers < 2 or len(pending) < PROCESS_POINTS) else "processes"
    threads = executor == "threads" and scheduler is None and workers > 0
    if chunk_size is None:
        per, cap = (4, 5000) if threads else (16, 1000)
        chunk_size = max(1, min(cap, math.ceil(len(pending) / (per * max(workers, 1)))))
    chunk_size = check_int("chunk_size", chunk_size, 1)
    spec = sweep.to_dict()
    if spec["study"] == "stability":
        # points that differ only in the gain next to each other: a chunk then holds
        # whole batches of one loop (see evaluate.run_chunk); rows are sorted at the end
        points = batch_order(sweep, pending)
    else:
        points = sweep.points(pending)
    chunks = _chunks(points, chunk_size)
    sid, columns = sweep.sweep_id, sweep.columns
    n_done, total = len(done), sweep.n_points

    fh = None
    if path is not None:
        new = restart or not path.exists() or path.stat().st_size == 0
        fh = open(path, "w" if new else "a", newline="", encoding="utf-8")
        writer = csv.writer(fh, lineterminator="\n")
        if new:
            writer.writerow(columns)
            fh.flush()

    def finish(chunk_rows):
        nonlocal n_done
        for r in chunk_rows:
            r["sweep_id"] = sid
            r["sample"] = r["point"] % sweep.samples
        values = row_columns(chunk_rows, columns)      # the batch, column by column
        if fh is not None:
            fh.write(csv_text(chunk_rows, columns, values))   # one write per batch
            fh.flush()
        rows.extend(map(dict, map(zip, repeat(columns), zip(*values))))
        n_done += len(chunk_rows)
        if progress is not None:
            progress(n_done, total, time.perf_counter() - t0)

    used, how = workers, "processes"
    try:
        if progress is not None:
            progress(n_done, total, 0.0)
        if scheduler is not None:
            used, how = run_dask(scheduler, spec, chunks, finish), "dask"
        elif workers == 0 or not chunks:
            used, how = 0, "serial"
            for ch in chunks:
                finish(run_chunk(spec, ch))
        elif threads:
            how = "threads"
            run_threads(workers, spec, chunks, finish)
        else:
            run_processes(workers, spec, chunks, finish)
    finally:
        if fh is not None:
            fh.close()
    rows.sort(key=lambda r: r["point"])
    return SweepResult(sweep, rows, len(pending), time.perf_counter() - t0, used, how)


def run_processes(workers: int, spec: dict, chunks: list, finish) -> None:
    """Chunks on the session's pool of ``workers`` processes (:func:`pool_of`)."""
    with pool_of(workers) as pool:
        futures = [pool.submit(run_chunk, spec, ch) for ch in chunks]
        _drain(futures, finish, cancel=False)


def _drain(futures: list, finish, cancel: bool = True) -> None:
    """``finish(result)`` of each future as it completes; on any error the rest are
    cancelled (unless ``cancel`` is false: the caller ends the pool) and the error
    is raised."""
    from concurrent.futures import as_completed

    try:
        for fut in as_completed(futures):
            finish(fut.result())
    except BaseException:
        if cancel:
            for fut in futures:
                fut.cancel()
        raise


def run_threads(workers: int, spec: dict, chunks: list, finish) -> None:
    """Chunks on ``workers`` threads of this process; ``finish`` runs in this thread.

    :func:`~.evaluate.run_chunk` is thread-safe: its Python part (validation,
    models and loops, the pole matching, the rows) runs under one lock, the
    stacked eigenvalue call (LAPACK, the GIL released) outside it, in parallel.
    """
    from concurrent.futures import ThreadPoolExecutor

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="beamavc-sweep")
    try:
        _drain([pool.submit(run_chunk, spec, ch) for ch in chunks], finish)
    except BaseException:
        # interrupted or failed: do not wait for the running chunks (their rows are
        # discarded; the CLI ends the process right after its clean-up)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


#: seconds to wait for a Dask scheduler to answer
CONNECT_TIMEOUT = 5


#: the comm protocols of dask.distributed (``distributed.comm.registry``)
DASK_PROTOCOLS = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def _shown(address: str) -> str:
    return address if len(address) <= 80 else address[:77] + "..."


def check_scheduler_address(address) -> str:
    """``address`` if it is spelled as a Dask scheduler address, else a one-line ValueError.

    The syntax is checked without dask installed, so that a typing mistake gets the same
    message on every machine; whether somebody answers there is ``_connect``'s job.
    """
    if not isinstance(address, str) or not address.strip():
        raise ValueError(f"scheduler must be an address such as 'tcp://host:8786', got "
                         f"{address!r}")
    scheme, sep, rest = address.partition("://")
    if sep and (scheme not in DASK_PROTOCOLS or not rest):
        raise ValueError(f"scheduler {_shown(address)!r} is not a Dask address: the protocol "
                         f"must be one of {', '.join(DASK_PROTOCOLS)} (e.g. 'tcp://host:8786')")
    return address


def _connect(Client, address):
    """A client of the scheduler ``address``; one-line errors naming ``scheduler``."""
    shown = _shown(check_scheduler_address(address))
    try:
        return Client(address, timeout=f"{CONNECT_TIMEOUT}s")
    except ValueError as exc:  # a malformed address: the user's input
        reason = " ".join(str(exc).split())[:200]
        raise ValueError(f"scheduler {shown!r} is not a Dask address: {reason}") from None
    except (OSError, TimeoutError) as exc:  # nobody answers there
        raise ConnectionError(f"scheduler {shown!r}: no answer from a Dask cluster within "
                              f"{CONNECT_TIMEOUT} s") from exc


def run_dask(scheduler, spec: dict, chunks: list, finish) -> int:
    if isinstance(scheduler, str) or scheduler is None:
        check_scheduler_address(scheduler)
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ValueError(f"scheduler {_shown(str(scheduler))!r}: running on a Dask cluster "
                         "needs dask.distributed: pip install 'beamavc[dask]'") from None
    own = not isinstance(scheduler, Client)
    client = _connect(Client, scheduler) if own else scheduler
    try:
        try:
            client.wait_for_workers(1, timeout=60)
        except TimeoutError:
            raise ValueError(f"the Dask cluster {client.scheduler.address} has no workers "
                             "(none joined within 60 s)") from None
        n = max(1, len(client.scheduler_info().get("workers", {})))
        futures = client.map(run_chunk, [spec] * len(chunks), chunks, pure=False)
        for fut in as_completed(futures):
            finish(fut.result())
        return n
    finally:
        if own:
            client.close()

