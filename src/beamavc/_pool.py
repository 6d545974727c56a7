"""Process pools of fresh interpreters for the package's parallel work (foundation).

One implementation for every local process pool: sweeps
(:mod:`beamavc.analyses.sweep.executors`), ``robust --workers`` and
``robust_critical_gain(workers=n)``. Workers are spawned with one BLAS thread
(:data:`WORKER_ENV`), start with SIGINT blocked and die with their parent; a
session keeps one pool per size (:func:`shared_pool`) so later runs skip the
interpreter start-up; :func:`pool_of` ends a pool at once on an error or an
interruption (its running tasks killed, not awaited), so Ctrl-C returns in
well under a second.
"""

from __future__ import annotations

import contextlib
import multiprocessing.context as _mpc
import os
import time

__all__ = ["WORKER_ENV", "abandon_pool", "die_with_parent", "pool_map", "pool_of",
           "process_pool", "shared_pool", "shutdown_pools", "worker_env"]


#: BLAS thread limits for worker processes: one process per core, one thread each
#: (multi-threaded BLAS on the small matrices of a point is 10-100x slower under load)
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def process_pool(workers: int):
    """Process pool of fresh ('spawn') interpreters that start with :data:`WORKER_ENV`."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=_quiet_spawn_context(mp),
                               initializer=die_with_parent, initargs=(os.getpid(),))


def _quiet_spawn_context(mp):
    """The 'spawn' context whose workers start with SIGINT blocked (see
    :class:`_QuietSpawnProcess`)."""
    import signal

    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - Windows
        return mp.get_context("spawn")
    return _QuietSpawnContext()


class _QuietSpawnProcess(_mpc.SpawnProcess):
    """A spawned worker that starts with SIGINT and SIGTERM blocked.

    A Ctrl-C goes to the whole process group: a worker still importing would
    print its own KeyboardInterrupt traceback. Workers never handle SIGINT (the
    parent ends them, :func:`abandon_pool`); the mask is inherited through fork
    and exec. SIGTERM is blocked too while the parent starts the process, so
    an interruption cannot leave a half-started worker (its EOFError
    traceback); :func:`die_with_parent` unblocks it in the worker. The
    parent's own signals wait only the milliseconds of ``start()``.
    """

    def start(self):
        import signal
        import threading

        sigs = (signal.SIGINT, signal.SIGTERM)
        main = threading.current_thread() is threading.main_thread()
        seen: list = []
        handlers = {}
        if main:   # the Python handlers run in the main thread whatever the mask: defer
            for sig in sigs:
                handlers[sig] = signal.signal(sig, lambda n, f: seen.append((n, f)))
        old = signal.pthread_sigmask(signal.SIG_BLOCK, set(sigs))
        try:
            super().start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
            for sig, h in handlers.items():
                signal.signal(sig, h)
        for n, f in seen[:1]:   # now that the worker has all it needs
            # the pool registers the process only after start() returns: the
            # interruption raised here would leave it unknown to abandon_pool
            _INTERRUPTED_STARTS.append(self)
            h = handlers.get(n)
            if callable(h):
                h(n, f)
            elif h == signal.SIG_DFL:
                signal.raise_signal(n)


#: workers whose start() ended in an interruption (killed by :func:`abandon_pool`)
_INTERRUPTED_STARTS: list = []


class _QuietSpawnContext(_mpc.SpawnContext):
    Process = _QuietSpawnProcess


def abandon_pool(pool) -> None:
    """End a process pool now: running chunks are killed, not awaited.

    An interrupted or failed sweep discards their rows anyway; waiting for them
    took 9-15 s after a Ctrl-C. The workers are killed (SIGKILL: they hold
    nothing to clean up); the pool's manager thread then sees them gone, fails
    the pending futures and releases the queues (their semaphores), which
    ``shutdown`` finishes. The futures must not be cancelled before (Python
    3.11's manager thread fails on a cancelled one).
    """
    queues = [getattr(pool, name, None) for name in ("_call_queue", "_result_queue")]
    kill = getattr(pool, "kill_workers", None)       # Python >= 3.14: the public way
    if callable(kill):
        with contextlib.suppress(Exception):
            kill()
    # before 3.14 the pool's worker processes are only in its (undocumented) _processes
    procs = list((getattr(pool, "_processes", None) or {}).values())
    procs += [p for p in _INTERRUPTED_STARTS if p not in procs]
    _INTERRUPTED_STARTS.clear()
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.kill()
    deadline = time.monotonic() + 1.0
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(max(deadline - time.monotonic(), 0.0))
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        with contextlib.suppress(Exception):
            manager.join(max(deadline - time.monotonic(), 0.2))
    if manager is None or not manager.is_alive():
        with contextlib.suppress(Exception):
            pool.shutdown(wait=True)
    else:  # pragma: no cover - the manager did not finish: do not wait for it
        with contextlib.suppress(Exception):
            pool.shutdown(wait=False)
    _release_semaphores(queues)


def _release_semaphores(queues) -> None:
    """Unlink the named semaphores of a pool's queues now, not when they are collected.

    Each queue's locks unlink their POSIX semaphore when garbage collected or at
    a normal exit (a multiprocessing finalizer). An interrupted run can keep a
    queue alive past its end (the half-started worker of an interrupted
    ``start()`` holds both queues in its arguments, referenced by the
    traceback) and the command line then ends by ``os._exit``: the resource
    tracker found them and printed "leaked semaphore objects" after a Ctrl-C.
    Running their finalizers here unlinks the names (an open semaphore stays
    usable by whoever still holds it) and tells the tracker.
    """
    from multiprocessing import util

    locks = {id(lock) for q in queues if q is not None
             for lock in (getattr(q, name, None) for name in ("_rlock", "_wlock", "_sem"))
             if lock is not None}
    if not locks:
        return
    with contextlib.suppress(Exception):
        for finalizer in list(getattr(util, "_finalizer_registry", {}).values()):
            ref = getattr(finalizer, "_weakref", None)
            if ref is not None and id(ref()) in locks:
                finalizer()


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: end this worker when the parent process dies (even by kill -9).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``; everywhere: a daemon thread
    that exits the worker once its parent process id changes (re-parenting).
    """
    import signal
    import sys
    import threading

    if hasattr(signal, "pthread_sigmask"):  # blocked while the parent started us
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent_pid:  # the parent died before the prctl
        os._exit(1)

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="beamavc-parent-watch", daemon=True).start()


class worker_env:
    """Set :data:`WORKER_ENV` (unless the user set them) while workers are spawned."""

    def __enter__(self):
        self.saved = {k: os.environ.get(k) for k in WORKER_ENV}
        for k, v in WORKER_ENV.items():
            os.environ.setdefault(k, v)
        return self

    def __exit__(self, *exc):
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        return False


_POOLS: dict = {}


def shared_pool(workers: int):
    """The persistent pool of ``workers`` processes of this session (made on first use).

    Later sweeps with as many workers reuse it: no interpreter start-up, and the
    workers keep their caches of models and loops. Shut down at exit, by
    :func:`shutdown_pools`, or after a sweep that failed or was interrupted.
    """
    import atexit

    pool = _POOLS.get(workers)
    if pool is None or getattr(pool, "_broken", False) or getattr(pool, "_shutdown_thread",
                                                                  False):
        if not _POOLS:
            atexit.register(shutdown_pools)
        pool = _POOLS[workers] = process_pool(workers)
    return pool


def shutdown_pools() -> None:
    """End the worker processes of :func:`shared_pool` (waits for running chunks)."""
    while _POOLS:
        _, pool = _POOLS.popitem()
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def pool_of(workers: int):
    """The session's pool of ``workers`` processes (:func:`shared_pool`) for one run.

    Workers are spawned (during ``submit``/``map``) with :data:`WORKER_ENV`. On
    any error or interruption (Ctrl-C, SIGTERM) the pool is ended at once by
    :func:`abandon_pool` (its running tasks killed, not awaited) and dropped
    from the session; otherwise it stays for the next run. Every local process
    pool of the command line (``sweep``, ``robust --workers``) runs in here.
    Do not cancel its futures on the way out (see :func:`abandon_pool`).
    """
    pool = shared_pool(workers)
    try:
        with worker_env():
            yield pool
    except BaseException:
        _POOLS.pop(workers, None)
        abandon_pool(pool)
        raise


def _apply(f, xs: list) -> list:
    return [f(x) for x in xs]


def pool_map(pool, f, xs, chunksize: int = 8) -> list:
    """``[f(x) for x in xs]`` on ``pool`` (of :func:`pool_of`), ``chunksize`` per task.

    Unlike ``pool.map`` nothing is cancelled when the wait is interrupted, so
    :func:`pool_of` ends the pool at once (see :func:`abandon_pool`).
    """
    xs = list(xs)
    futures = [pool.submit(_apply, f, xs[i:i + chunksize])
               for i in range(0, len(xs), chunksize)]
    return [y for fut in futures for y in fut.result()]
