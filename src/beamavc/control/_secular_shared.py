"""Secular problems shared by the loops of the same data.

A loop rebuilt on the same plant and controller (``loop.with_gain``, a fresh
``FeedbackLoop`` of the same model: ``beamavc margin`` runs the critical gain,
the best gain and the margins on three) gets the same
:class:`~beamavc.control.secular.SecularProblem`, with the certified roots of
the gains already solved (its gains are the scanned gain g of ``K_f + g K_v``,
the same in each). Per thread: a problem keeps its last iteration's state
(``_last_error``, ``_anchors``) between calls.
"""

from __future__ import annotations

import threading

import numpy as np

#: the last few problems by thread and data (:func:`key`), most recently used last
PROBLEMS: dict = {}
#: how many are kept
KEPT = 2
_LOCK = threading.Lock()


def key(parts) -> tuple:
    """The thread and everything a problem is built from: the bytes of each array (and
    of the controllers' state-space matrices; None for no controller)."""
    out = [threading.get_ident()]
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
    with _LOCK:
        sec = PROBLEMS.pop(k, None)
        if sec is None:
            sec = build()
        while len(PROBLEMS) >= KEPT:
            PROBLEMS.pop(next(iter(PROBLEMS)))
        PROBLEMS[k] = sec
    return sec


def forget() -> None:
    """Drop every shared problem (the next loop solves from scratch)."""
    with _LOCK:
        PROBLEMS.clear()
