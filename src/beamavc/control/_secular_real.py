"""The modal sums of the secular function and of its residues, in blocks.

``sum_k T_k(s) B_k`` and ``sum_k T'_k(s) B_k`` with ``T_k = 1 / ((s - l_k+)(s -
l_k-))`` in its factored form (no cancellation next to a pole), each point's
own mode left out, in cache-sized blocks: at real points in real arithmetic
(:func:`modal_sums_real`; the roots about the real poles of overdamped modes -
most of them in a Rayleigh-damped model at N = 10^4 - stay exactly on the real
axis, where every T_k is real: real arrays cost a third of the complex ones
per root-mode pair), elsewhere in complex arithmetic
(:func:`modal_sums_complex`). Used by
:meth:`beamavc.control.secular.SecularProblem._modal_sums` (the problem's
numerators) and by the row-only simulation's residues
(:mod:`beamavc.simulation._rows`, its own numerators).
"""

from __future__ import annotations

import contextlib

import numpy as np

#: entries (roots x modes) of one block of complex work: a block's few passes stay in
#: cache (with 128 roots per block at 10^4 modes, 20 MB arrays, each pair cost 33 ns
#: instead of 6 ns)
COMPLEX_ENTRIES = 1 << 15
#: entries of one block of real work: the complex block in bytes
_BLOCK_ENTRIES = 1 << 16


@contextlib.contextmanager
def complex_sums(problem):
    """Within: ``problem`` sums at real points in complex arithmetic too.

    Its rounding lets two real roots merged inside the -1/beta cluster leave the
    axis to form the complex pair they may stand for; the exact real sums keep
    them on it, until :meth:`~beamavc.control.secular.SecularProblem._off_axis`
    pushes them 1e-6 |s| away and the Aberth iteration brings them back to the
    pair 1e-9 |s| from the axis linearly (ratio ~0.94 per iteration). The
    continuation of a root locus meets such pairs at every gain step (``rlocus
    -N 1000`` 10 s with the real sums, 5.6-6.1 s without); the one-gain solve
    tries the real sums first (a third of the work per pair at N = 10^4).
    """
    old = problem.__dict__.get("_real_axis", True)
    problem._real_axis = False
    try:
        yield problem
    finally:
        problem._real_axis = old


def modal_sums_complex(problem, s, md, B):
    """``sum_k T_k(s) B_k`` and ``sum_k T'_k(s) B_k`` at complex points ``s``.

    ``T_k = 1 / ((s - l_k+)(s - l_k-))`` of ``problem``'s modes (its ``lp``,
    ``lm``), ``-dT/ds = (2 s - l+ - l-) T^2``, the term of each point's own mode
    ``md`` (-1: none) left out; ``B``: (modes, columns) complex numerators.

    Returns
    -------
    TB, TdB : ndarray
        (n, columns) complex sums with T and with dT/ds.
    """
    n = s.size
    TB = np.empty((n, B.shape[1]), complex)
    TdB = np.empty((n, B.shape[1]), complex)
    rows = max(1, COMPLEX_ENTRIES // max(problem.m, 1))
    for c0 in range(0, n, rows):
        sc = s[c0:c0 + rows, None]
        a = sc - problem.lp[None, :]
        b = sc - problem.lm[None, :]
        T = a * b
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            np.reciprocal(T, out=T)               # the own mode's entry (maybe 1/0) dropped
            a += b
            a *= T
            a *= T
        own = md[c0:c0 + rows]
        k = np.flatnonzero(own >= 0)
        T[k, own[k]] = 0.0
        a[k, own[k]] = 0.0
        TB[c0:c0 + rows] = T @ B
        TdB[c0:c0 + rows] = a @ B
    np.negative(TdB, out=TdB)
    return TB, TdB


def modal_sums_real(problem, x, md, B=None):
    """:func:`modal_sums_complex` at real points ``x``, in real arithmetic.

    ``(s - l+)(s - l-)`` is ``(x - l+)(x - l-)`` for an overdamped mode (real
    poles) and ``(x - Re l)^2 + (Im l)^2`` for an underdamped one, both without
    cancellation. ``B``: (modes, columns) real numerators, by default the
    problem's non-zero columns of ``[bq, bv]``.

    Returns
    -------
    TB, TdB : ndarray
        (n, columns) real sums with T and with dT/ds.
    """
    cache = problem.__dict__
    if "_real_modes" not in cache:
        Bp = np.hstack([problem.bq, problem.bv])
        cols = np.flatnonzero(np.any(Bp != 0, axis=0))    # the problem's non-zero columns
        cache["_real_modes"] = (np.ascontiguousarray(problem.lp.real),
                                np.ascontiguousarray(problem.lm.real),
                                np.ascontiguousarray(problem.lp.imag ** 2),
                                np.ascontiguousarray(Bp[:, cols], dtype=float))
    rp, rm, im2, Bp = cache["_real_modes"]
    B = Bp if B is None else np.ascontiguousarray(B, dtype=float)
    with_im = bool(np.any(im2))
    n = x.size
    TB = np.empty((n, B.shape[1]))
    TdB = np.empty((n, B.shape[1]))
    rows = max(1, _BLOCK_ENTRIES // max(rp.size, 1))
    every = bool(np.all(md >= 0))               # each point has its own mode
    span = np.arange(rows)
    for c0 in range(0, n, rows):
        xc = x[c0:c0 + rows, None]
        a = xc - rp[None, :]
        b = xc - rm[None, :]
        T = a * b
        if with_im:
            T += im2[None, :]
        np.reciprocal(T, out=T)
        a += b
        a *= T
        a *= T
        own = md[c0:c0 + rows]
        k = span[:own.size] if every else np.flatnonzero(own >= 0)
        T[k, own[k]] = 0.0
        a[k, own[k]] = 0.0
        TB[c0:c0 + rows] = T @ B
        TdB[c0:c0 + rows] = a @ B
    np.negative(TdB, out=TdB)
    return TB, TdB
