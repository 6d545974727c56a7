"""One BLAS thread for the calling thread while a sweep evaluates (internal).

Sweep points are small matrix problems: a multi-threaded BLAS on them costs more
than it saves, and on a busy machine its spinning threads make a cold sweep 3-10x
slower (measured on 2 shared cores). Worker processes start with
``OPENBLAS_NUM_THREADS=1``; the threads of this process (the serial and thread
executors) use OpenBLAS's ``openblas_set_num_threads_local``, which sets the
count for the calling thread only (OpenBLAS >= 0.3.27: numpy's and scipy's
wheels). Where that symbol is missing (another BLAS, another platform) this is a
no-op.
"""

from __future__ import annotations

import contextlib
import ctypes
import sys

_SETTERS: tuple = (-1, [])       # (len(sys.modules) when scanned, setters)


def _setters() -> list:
    """``openblas_set_num_threads_local`` of every OpenBLAS loaded in this process
    (rescanned when modules were imported since: scipy brings its own OpenBLAS)."""
    global _SETTERS
    if _SETTERS[0] == len(sys.modules):
        return _SETTERS[1]
    n_modules = len(sys.modules)
    found = []
    if sys.platform.startswith("linux"):
        try:
            with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
                paths = sorted({line.split()[-1] for line in fh
                                if "openblas" in line.lower() and ".so" in line})
        except OSError:  # pragma: no cover - no procfs
            paths = []
        for path in paths:
            try:
                fn = ctypes.CDLL(path).openblas_set_num_threads_local
            except (OSError, AttributeError):
                continue
            fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_int]
            found.append(fn)
    _SETTERS = (n_modules, found)
    return found


@contextlib.contextmanager
def single_blas_thread():
    """Run the block with one BLAS thread in the calling thread (restored after)."""
    setters = _setters()
    saved = [fn(1) for fn in setters]
    try:
        yield
    finally:
        for fn, n in zip(setters, saved):
            fn(n)
