"""Certified holds for the secular continuation: Kantorovich's bound on a free Newton step.

Along a root locus most roots of a large plant barely move from one gain to the
next. A root's *anchor* (the point z of its last evaluation, with f, f' and their
gain slopes there: f is affine in the gain at a fixed point, see
:meth:`~beamavc.control.secular.SecularProblem.evaluate`) gives its Newton step
at any new gain without evaluating anything. This module decides, rigorously,
when that free step is already the root to the tolerance:

Kantorovich (analytic f on the disc ``|s - z| <= rho``): with
``beta = |f(z) / f'(z)|``, ``L = sup |f''| / |f'(z)|`` on the disc and
``h = beta L <= 1/2``, f has a root zeta with
``|zeta - z| <= r* = 2 beta / (1 + sqrt(1 - 2 h)) <= 2 beta``; if ``r* <= rho``
the Taylor remainder bounds the error of the step ``z1 = z - f / f'``:
``|zeta - z1| <= L r*^2 / 2``. A root is held (not evaluated) when that error
is below the tolerance of Newton's convergence test.

The bound of ``|f''|`` comes from per-anchor, gain-independent bounds of the
plant on the disc (``rho`` a quarter of the distance from z to the nearest
other open-loop pole, a pole of f): for ``f = delta G(s) + H(s)`` with
``G = 1 + K . P_k`` (``P_k`` the plant without the root's own mode) and ``H``
the own mode's (or own controller pole's) term,
``f'' = 2 G' + delta G'' + H''`` and each factor is bounded term by term,
``|1 / (s - l)| <= 1 / (|z - l| - rho)``: one O(modes) pass per anchor
(:func:`anchor_bounds`, cached on the problem per origin and anchor point, so a
held root pays it once), the controller (a few poles) bounded at each gain.
A stored disc serves every later anchor well inside it (the suprema hold on the
sub-disc). The open-loop anchors (every root at its origin, ``delta = 0``) are one
evaluation for every gain (:func:`origin_anchors`, cached): a locus from g = 0
holds the roots that barely move from the first step on.

Exact up to the rounding of f itself (the same premise as Newton's own
convergence test).
"""

from __future__ import annotations

import numpy as np

__all__ = ["anchor_bounds", "certified_hold", "origin_anchors", "start_anchors"]

EPS = float(np.finfo(float).eps)
#: the disc about an anchor: this fraction of the distance to the nearest other pole
RHO_FRACTION = 0.25
#: float sums of positive terms: inflated by this (relative rounding of <= 10^6 terms)
_INFLATE = 1.0 + 1e-8
#: anchors tried for a hold: free Newton step below this fraction of the disc (the
#: others are evaluated anyway: no bound pass spent on them)
_TRY = 0.008


def origin_anchors(sec):
    """Anchors of every root at its open-loop origin (delta = 0), valid at any gain.

    ``(point, at, parts, valid)`` in the layout of
    :meth:`~beamavc.control.secular.SecularProblem.newton`'s anchors (roots in origin
    order, ``oidx = arange(n)``): one evaluation with gain slopes at g = 0, cached.
    """
    out = sec.__dict__.get("_origin_anchors")
    if out is None:
        n = sec.n
        point = np.zeros(n, complex)
        f0, d0, f1, d1 = sec.evaluate(point, np.arange(n), 0.0, slopes=True)
        parts = np.array([f0, f1, d0, d1])
        out = (point, np.zeros(n), parts, np.isfinite(parts).all(axis=0))
        sec.__dict__["_origin_anchors"] = out
    p, a, parts, v = out
    return p.copy(), a.copy(), parts.copy(), v.copy()


def start_anchors(sec, delta, oidx):
    """The anchors a locus starts from: the origins' (:func:`origin_anchors`) when the
    roots are the open-loop poles in origin order (``delta = 0``), else None."""
    oidx = np.asarray(oidx)
    if oidx.size == sec.n and np.array_equal(oidx, np.arange(sec.n)) and not np.any(delta):
        return origin_anchors(sec)
    return None


def _store(sec):
    st = sec.__dict__.get("_hold_bounds")
    if st is None:
        n, ny = sec.n, sec.bq.shape[1]
        st = {"delta": np.full(n, np.nan + 0j), "rho": np.zeros(n),
              "P": np.zeros((3, n, ny)), "N": np.zeros((3, n, ny)),
              "e": np.zeros((n, sec.n_controller))}
        sec.__dict__["_hold_bounds"] = st
    return st


def anchor_bounds(sec, delta, oidx):
    """Gain-independent bounds on the disc about each anchor ``o + delta`` (cached).

    Returns
    -------
    dict of ndarray
        ``rho`` (n,): the disc radius [rad/s]; ``P`` (3, n, ny): bounds of
        ``|P_c|, |P_c'|, |P_c''|`` per signal c of the plant without the root's own
        mode; ``N`` (3, n, ny): the same of the own mode's term
        ``(bq + s bv) / (s - partner)`` (0 for a controller origin); ``e`` (n, nc):
        ``|z - p_l| - rho`` per controller pole (inf for the own one).
    """
    delta = np.asarray(delta, dtype=complex)
    oidx = np.asarray(oidx)
    st = _store(sec)
    # a stored disc that holds the new anchor well inside serves it: the bounds are
    # suprema over that disc, so they hold on the sub-disc about the anchor of radius
    # rho' - |delta - delta'| (the roots of high modes stay by their origins' discs)
    with np.errstate(invalid="ignore"):
        room = st["rho"][oidx] - np.abs(delta - st["delta"][oidx])
    have = room >= 0.5 * st["rho"][oidx]
    todo = np.flatnonzero(~have)
    if todo.size:
        _compute(sec, st, delta[todo], oidx[todo])
    # two roots about one origin (a pole set started from a reduced problem): the later
    # one's bounds are stored; a root whose anchor is outside the stored disc gets none
    with np.errstate(invalid="ignore"):
        room = st["rho"][oidx] - np.abs(delta - st["delta"][oidx])
    ok = room >= 0.5 * st["rho"][oidx]
    return {"ok": ok, "rho": np.where(ok, room, 0.0), "P": st["P"][:, oidx],
            "N": st["N"][:, oidx], "e": st["e"][oidx]}


def _compute(sec, st, delta, oidx):
    z = sec.origin[oidx] + delta
    n = z.size
    # the nearest open-loop pole other than the root's own origin (a pole of f)
    k = min(3, sec.n)
    d, j = sec.origin_tree().query(np.column_stack([z.real, z.imag]), k=k)
    d, j = np.atleast_2d(d).reshape(n, k), np.atleast_2d(j).reshape(n, k)
    d = np.where(j == oidx[:, None], np.inf, d)
    dmin = np.min(d, axis=1)
    rho = RHO_FRACTION * np.where(np.isfinite(dmin), dmin, np.abs(z) + 1.0)
    smax = np.abs(z) + rho
    md = sec.omode[oidx]
    ny = sec.bq.shape[1]
    Wq, Wv = np.abs(sec.bq), np.abs(sec.bv)
    W = np.hstack([Wq, Wv])
    cols = np.flatnonzero(np.any(W != 0, axis=0))
    Wc = W[:, cols]
    P = np.zeros((3, n, ny))
    S = np.zeros((3, n, 2 * ny))          # sums t_i @ [|bq|, |bv|]
    rows = sec.block_rows()
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        for c0 in range(0, n, rows):
            zc = z[c0:c0 + rows, None]
            r = rho[c0:c0 + rows, None]
            ia = 1.0 / (np.abs(zc - sec.lp[None, :]) - r)
            ib = 1.0 / (np.abs(zc - sec.lm[None, :]) - r)
            own = md[c0:c0 + rows]
            kk = np.flatnonzero(own >= 0)
            ia[kk, own[kk]] = 0.0
            ib[kk, own[kk]] = 0.0
            t0 = ia * ib
            u = ia + ib
            t2 = u * u
            t2 += ia * ia
            t2 += ib * ib
            t2 *= t0
            t1 = t0 * u
            for i, t in enumerate((t0, t1, t2)):
                S[i][c0:c0 + rows, cols] = t @ Wc
    Sq, Sv = S[:, :, :ny], S[:, :, ny:]
    sm = smax[:, None]
    P[0] = np.abs(sec.D)[None, :] + Sq[0] + sm * Sv[0]
    P[1] = Sv[0] + Sq[1] + sm * Sv[1]
    P[2] = 2.0 * Sv[1] + Sq[2] + sm * Sv[2]
    N = np.zeros((3, n, ny))
    rr = np.flatnonzero(md >= 0)
    if rr.size:
        q0 = 1.0 / (np.abs(z[rr] - sec.partner[oidx[rr]]) - rho[rr])
        a = Wq[md[rr]] + smax[rr, None] * Wv[md[rr]]
        bv = Wv[md[rr]]
        q = q0[:, None]
        N[0, rr] = a * q
        N[1, rr] = bv * q + a * q * q
        N[2, rr] = 2.0 * bv * q * q + 2.0 * a * q ** 3
    e = np.abs(z[:, None] - sec.cpoles[None, :]) - rho[:, None]
    crow = np.flatnonzero(sec.octrl[oidx] >= 0)
    e[crow, sec.octrl[oidx[crow]]] = np.inf
    bad = ~(np.isfinite(P).all(axis=(0, 2)) & np.isfinite(N).all(axis=(0, 2))
            & (np.min(e, axis=1, initial=np.inf) > 0) & (rho > 0))
    o = oidx
    st["delta"][o] = np.where(bad, np.nan + 0j, delta)
    st["rho"][o] = rho
    st["P"][:, o] = P * _INFLATE
    st["N"][:, o] = N * _INFLATE
    st["e"][o] = e


def certified_hold(sec, anchors, oidx, g, tol):
    """Roots whose free Newton step from the anchor at gain ``g`` is certified.

    Parameters
    ----------
    sec : SecularProblem
    anchors : tuple
        ``(point, at, parts, valid)`` as left by
        :meth:`~beamavc.control.secular.SecularProblem.newton`.
    oidx : ndarray of int
        The roots' origins.
    g : float or ndarray
        The new gain (or one per root).
    tol : ndarray
        Per root the error allowed [rad/s] (Newton's convergence tolerance).

    Returns
    -------
    held : ndarray of bool
        Roots taken without evaluation.
    new : ndarray of complex
        The stepped displacements ``point - f / f'`` (valid where held).
    err : ndarray
        Bound of the distance of each held root to a true root [rad/s].
    """
    a_point, a_at, a_parts, a_valid = anchors
    oidx = np.asarray(oidx)
    n = oidx.size
    held = np.zeros(n, bool)
    err = np.full(n, np.inf)
    with np.errstate(all="ignore"):
        dg = g - a_at
        fa = a_parts[0] + dg * a_parts[1]
        da = a_parts[2] + dg * a_parts[3]
        step = np.where(fa == 0, 0.0, fa / da)
    new = a_point - step
    beta = np.abs(step)
    ok = a_valid & np.isfinite(step) & (da != 0)
    cand = np.flatnonzero(ok)
    if cand.size == 0:
        return held, new, err
    # cheap filter first: the step must fit well inside a quarter of the distance to the
    # nearest other pole (no bound pass is spent on roots that are evaluated anyway)
    z = sec.origin[oidx[cand]] + a_point[cand]
    dd, jj = sec.origin_tree().query(np.column_stack([z.real, z.imag]), k=min(2, sec.n))
    dd, jj = dd.reshape(cand.size, -1), jj.reshape(cand.size, -1)
    dnear = np.min(np.where(jj == oidx[cand, None], np.inf, dd), axis=1)
    cand = cand[2.0 * beta[cand] <= _TRY * RHO_FRACTION * dnear]
    if cand.size == 0:
        return held, new, err
    b = anchor_bounds(sec, a_point[cand], oidx[cand])
    gc = np.broadcast_to(np.asarray(g, dtype=float), (n,))[cand]
    rho = b["rho"]
    P0, P1, P2 = b["P"]
    N0, N1, N2 = b["N"]
    # the controller on the disc: K = Df + g Dv + sum_l mult_l R_l / (s - p_l)
    K0 = np.abs(sec.Df + gc[:, None] * sec.Dv)
    K1 = np.zeros_like(K0)
    K2 = np.zeros_like(K0)
    C0 = np.zeros_like(K0)                 # |mult R| of the own controller pole
    if sec.n_controller:
        mult = np.where(sec.cvar[None, :], gc[:, None], 1.0)          # (c, nc)
        absR = np.abs(mult[:, :, None] * sec.cres[None, :, :])        # (c, nc, ny)
        with np.errstate(divide="ignore"):
            ie = 1.0 / b["e"]                                         # 0 for the own pole
        K0 = K0 + np.einsum("cl,clj->cj", ie, absR)
        K1 = np.einsum("cl,clj->cj", ie ** 2, absR)
        K2 = 2.0 * np.einsum("cl,clj->cj", ie ** 3, absR)
        crow = np.flatnonzero(sec.octrl[oidx[cand]] >= 0)
        C0[crow] = absR[crow, sec.octrl[oidx[cand[crow]]]]
    G1 = np.sum(K1 * P0 + K0 * P1, axis=1)
    G2 = np.sum(K2 * P0 + 2.0 * K1 * P1 + K0 * P2, axis=1)
    H2 = np.sum(K2 * N0 + 2.0 * K1 * N1 + K0 * N2 + C0 * P2, axis=1)
    F2 = (2.0 * G1 + (np.abs(a_point[cand]) + rho) * G2 + H2) * _INFLATE
    with np.errstate(all="ignore"):
        L = F2 / np.abs(da[cand])
        h = beta[cand] * L
        rstar = 2.0 * beta[cand] / (1.0 + np.sqrt(np.maximum(1.0 - 2.0 * h, 0.0)))
        e = 0.5 * L * rstar * rstar
    good = b["ok"] & (h <= 0.5) & (rstar <= rho) & np.isfinite(e) & (e <= tol[cand])
    held[cand[good]] = True
    err[cand[good]] = e[good]
    return held, new, err
