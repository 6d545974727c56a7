"""One BLAS thread for small dense kernels (internal, foundation layer).

Small matrix problems (a sweep point, a command on a model of a few hundred
degrees of freedom) gain nothing from a multi-threaded BLAS, and on a busy
machine its spinning threads make them 2-10x slower (measured on 2 shared
cores at load 6-8: dense eig/eigh/SVD of 100..800 x 100..800 matrices were
1.1-15x slower with 2 OpenBLAS threads than with 1; docs/benchmarks.md).

:func:`single_blas_thread` limits the calling thread: for every OpenBLAS already
loaded, ``openblas_set_num_threads_local`` (per thread; OpenBLAS >= 0.3.27,
scipy's wheels) or else the process-wide ``openblas_set_num_threads`` while any
thread is inside a block (numpy's wheels bundle an older OpenBLAS without the
per-thread call); and for a BLAS loaded inside the block (the command line
imports numpy only when a command runs) ``OPENBLAS_NUM_THREADS=1`` and its
siblings in the environment, unless the user set them. Another BLAS or platform:
no-op. :func:`small_problem_threads` applies it when a problem is small
(:data:`SMALL_DOF`) or so large that only banded and sparse kernels run
(:data:`SPARSE_DOF`); the command runner does so for every command on such a
beam model. Worker processes of sweeps start
with the same environment (``beamavc._pool.WORKER_ENV``).
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import threading

#: environment limits read by a BLAS when it loads (a user's own setting wins)
ONE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: degrees of freedom up to which a problem's dense kernels run on one BLAS thread:
#: on the 2-core machine 2 threads lost at every size up to 800 x 800 under load, and
#: gain at most ~1.4x on matrix products above a few hundred when the machine is quiet
SMALL_DOF = 500

#: degrees of freedom from which a problem's kernels are banded or sparse only (a dense
#: n x n matrix would be 3.2 GB): long-vector BLAS, where extra threads only spin (frf
#: -N 100000 --method direct: 2.2 s of CPU with 2 OpenBLAS threads, 0.9 s with one)
SPARSE_DOF = 20_000

_PREFIXES = ("openblas", "scipy_openblas")
_SUFFIXES = ("", "64_")
_SCAN: tuple = (-1, [], [])      # (len(sys.modules) when scanned, local setters, globals)
_LOCK = threading.Lock()
_GLOBAL = {"depth": 0, "saved": []}   # blocks inside, counts saved by the first one


def _symbol(lib, name: str):
    for prefix in _PREFIXES:
        for suffix in _SUFFIXES:
            fn = getattr(lib, f"{prefix}_{name}{suffix}", None)
            if fn is not None:
                return fn
    return None


def _scan() -> tuple[list, list]:
    """The thread-count controls of every OpenBLAS loaded in this process.

    ``openblas_set_num_threads_local`` (per calling thread; OpenBLAS >= 0.3.27,
    scipy's wheels) where it exists, else the process-wide
    ``openblas_set_num_threads`` with its getter (numpy's wheels bundle an older
    OpenBLAS, with a ``64_`` suffix). Rescanned when modules were imported since
    (numpy and scipy each bring their own OpenBLAS).
    """
    global _SCAN
    if _SCAN[0] == len(sys.modules):
        return _SCAN[1], _SCAN[2]
    import ctypes

    n_modules = len(sys.modules)
    local, glob = [], []
    if sys.platform.startswith("linux"):
        try:
            with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
                paths = sorted({line.split()[-1] for line in fh
                                if "openblas" in line.lower() and ".so" in line})
        except OSError:  # pragma: no cover - no procfs
            paths = []
        for path in paths:
            try:
                lib = ctypes.CDLL(path)
            except OSError:  # pragma: no cover
                continue
            fn = _symbol(lib, "set_num_threads_local")
            if fn is not None:
                fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_int]
                local.append(fn)
                continue
            put, get = _symbol(lib, "set_num_threads"), _symbol(lib, "get_num_threads")
            if put is not None and get is not None:
                put.restype, put.argtypes = None, [ctypes.c_int]
                get.restype, get.argtypes = ctypes.c_int, []
                glob.append((put, get))
    _SCAN = (n_modules, local, glob)
    return local, glob


def _enter_global(glob: list) -> None:
    # process-wide counts: the first block in saves and sets 1, the last one out restores
    with _LOCK:
        if _GLOBAL["depth"] == 0:
            _GLOBAL["saved"] = [(put, get()) for put, get in glob]
            for put, _ in glob:
                put(1)
        _GLOBAL["depth"] += 1


def _leave_global() -> None:
    with _LOCK:
        _GLOBAL["depth"] -= 1
        if _GLOBAL["depth"] == 0:
            for put, n in _GLOBAL["saved"]:
                put(n)
            _GLOBAL["saved"] = []


@contextlib.contextmanager
def single_blas_thread():
    """Run the block with one BLAS thread in the calling thread (restored after).

    A per-thread limit where the OpenBLAS has one; a process-wide one (held
    while any thread is inside such a block) where it has not. A BLAS first
    loaded inside the block starts single-threaded (the environment limits of
    :data:`ONE_THREAD_ENV`, unless already set, hold during the block) and stays
    so in this process.
    """
    local, glob = _scan()
    saved = [fn(1) for fn in local]
    _enter_global(glob)
    # the environment only before numpy (and its BLAS) is loaded: never while threads
    # that use numpy may be running
    added = [] if "numpy" in sys.modules else [k for k in ONE_THREAD_ENV
                                               if k not in os.environ]
    for k in added:
        os.environ[k] = ONE_THREAD_ENV[k]
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)
        _leave_global()
        for fn, n in zip(local, saved):
            fn(n)


def small_problem_threads(n_dof: int | None):
    """:func:`single_blas_thread` unless the problem has large dense kernels.

    One thread for ``n_dof`` <= :data:`SMALL_DOF` (small dense matrices) and for
    ``n_dof`` >= :data:`SPARSE_DOF` (banded and sparse kernels only); no limit in
    between, where dense n x n kernels of a few hundred and more can use the
    cores, and when ``n_dof`` is None (size not known up front, e.g. a plant read
    from a file).
    """
    if n_dof is not None and (0 < n_dof <= SMALL_DOF or n_dof >= SPARSE_DOF):
        return single_blas_thread()
    return contextlib.nullcontext()


def _problem_dof(obj) -> int | None:
    """Degrees of freedom of an analysis' first argument: a model, a loop's model, or a
    state-space system (half its states: a model of n DOFs has 2n)."""
    for x in (obj, getattr(obj, "model", None)):
        n = getattr(x, "n_dof", None)
        if isinstance(n, int) and not isinstance(n, bool):
            return n
    n = getattr(obj, "n_states", None)
    if isinstance(n, int) and not isinstance(n, bool) and n > 0:
        return max(1, n // 2)
    return None


def small_problem(fn):
    """Decorate a public analysis ``fn(model_or_loop_or_system, ...)``: it runs under
    :func:`small_problem_threads` of its first argument's size (a model, a loop with
    a ``model``, a state-space system; anything else: no limit), so that the Python
    API limits the BLAS threads of small problems as the command line does."""
    @functools.wraps(fn)
    def run(*args, **kwargs):
        with small_problem_threads(_problem_dof(args[0]) if args else None):
            return fn(*args, **kwargs)
    return run
