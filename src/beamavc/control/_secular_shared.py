"""Secular problems shared by the loops of the same data.

A loop rebuilt on the same plant and controller (``loop.with_gain``, a fresh
``FeedbackLoop`` of the same model: ``beamavc margin`` runs the critical gain,
the best gain and the margins on three) gets the same
:class:`~beamavc.control.secular.SecularProblem`, with the certified roots of
the gains already solved (its gains are the scanned gain g of ``K_f + g K_v``,
the same in each). Each thread keeps its own last few problems; a problem's
solves (:meth:`~beamavc.control.secular.SecularProblem.poles`, ``locus``,
``stacked_poles``, and ``newton``, which analyses call too) hold its lock
(:func:`serialised`), since they keep their last iteration's state on it
(``_last_error``, ``_anchors``) and a loop object (its kernel caches its
problem) may be used from several threads.
"""

from __future__ import annotations

import functools
import threading
import weakref

import numpy as np

#: per thread, the last few problems by data (:func:`key`), most recently used last
_LOCAL = threading.local()
#: how many each thread keeps
KEPT = 2
#: guards the creation of the problems' locks (:func:`lock_of`)
_LOCK = threading.Lock()


def _problems() -> dict:
    """This thread's problems (dropped with the thread)."""
    if not hasattr(_LOCAL, "problems"):
        _LOCAL.problems = {}
    return _LOCAL.problems


#: each problem's own re-entrant lock (kept here, not on the problem: a loop that has
#: run an analysis still pickles, e.g. for a process pool)
_LOCKS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def lock_of(problem) -> threading.RLock:
    """The lock of ``problem`` (made on first use)."""
    with _LOCK:
        lock = _LOCKS.get(problem)
        if lock is None:
            lock = _LOCKS[problem] = threading.RLock()
    return lock


def serialised(method):
    """A problem's method run under the problem's own lock (:func:`lock_of`)."""
    @functools.wraps(method)
    def run(self, *args, **kwargs):
        with lock_of(self):
            return method(self, *args, **kwargs)
    return run


def key(parts) -> tuple:
    """Everything a problem is built from: the bytes of each array (and of the
    controllers' state-space matrices; None for no controller)."""
    out = []
    for p in parts:
        arrs = [p] if p is None or isinstance(p, np.ndarray) else \
            [getattr(p, k, None) for k in ("A", "B", "C", "D")]
        for a in arrs:
            if a is None:
                out.append(None)
                continue
            a = np.ascontiguousarray(np.asarray(a))
            out.append((a.dtype.str, a.shape, a.tobytes()))
    return tuple(out)


def shared(parts, build):
    """The problem of the data ``parts`` (built by ``build()`` the first time)."""
    k = key(parts)
    problems = _problems()
    sec = problems.pop(k, None)
    if sec is None:
        sec = build()
    while len(problems) >= KEPT:
        problems.pop(next(iter(problems)))
    problems[k] = sec
    return sec


def forget() -> None:
    """Drop this thread's shared problems (its next loop solves from scratch)."""
    _problems().clear()
