"""Structured eigen-solvers of the modal plant and its rank-one feedback (package-internal).

* :func:`open_loop_eig` -- the modal plant in closed form, per 2 x 2 block.
* :func:`rank_one_eig` -- ``A_ol + b k^T`` (static SISO feedback) by the
  secular equation: O(N^2) Newton from the first-order (perturbation)
  roots, certified by the eigenvector condition; a dense eigenvalue start
  (O(N^3)) only where that does not converge.
"""

from __future__ import annotations

import math

import numpy as np

from . import _engine as eng

__all__ = ["EPS", "conjugate_halves", "open_loop_eig", "rank_one_eig"]

EPS = float(np.finfo(float).eps)
#: Newton iterations of the O(N^2) secular solve before the dense start is used
_NEWTON_ITERATIONS = 40
#: rows of the (roots x poles) secular arrays evaluated at once (memory, cache)
_ROW_BLOCK = 64
#: relative residual (per unit condition) of the eigenbasis partition of unity check
_PARTITION_TOL = 1e-8


def open_loop_eig(w, zeta, factored=False):
    """Eigen-data of the modal plant in closed form, per 2x2 block of mode n.

    States [q, q']; mode n has lambda = -zeta w +- j w sqrt(1 - zeta^2)
    (overdamped: two real roots, the small one as w^2 / lambda_big without
    cancellation) and eigenvectors e_q + lambda e_q'. Critically damped
    modes are defective: the condition number is reported as infinite.
    Vectorised over the modes (O(N) work besides the (2N, r) output arrays);
    ``factored=True`` returns X and Y as operators (``C @ X``, ``Y @ x`` in
    O(N) per row or column; ``toarray()``) instead of dense arrays.
    """
    w = np.asarray(w, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    m = w.size
    bad = (np.abs(zeta - 1.0) < 1e-8) | (w == 0.0)
    if np.any(bad):
        first = int(np.flatnonzero(bad)[0])
        lam_b = []
        for n in range(first):   # the eigenvalues up to the defective mode (as before)
            wn, zn = float(w[n]), float(zeta[n])
            if zn < 1.0:
                lam_b.append(complex(-zn * wn, wn * math.sqrt(1.0 - zn * zn)))
            else:
                big = -wn * (zn + math.sqrt(zn * zn - 1.0))
                lam_b += [complex(big), complex(wn * wn / big)]
        return np.array(lam_b + [-float(w[first])], complex), None, None, None, math.inf
    under = zeta < 1.0
    # per mode: la (kept), lb (its partner), one or two kept eigenvalues
    zu = np.where(under, zeta, 0.0)
    lu = -zu * w + 1j * w * np.sqrt(np.maximum(1.0 - zu * zu, 0.0))
    zo = np.where(under, 2.0, zeta)
    big = -w * (zo + np.sqrt(zo * zo - 1.0))
    small = w * w / big
    counts = np.where(under, 1, 2)
    mode = np.repeat(np.arange(m), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    second = np.zeros(mode.size, bool)
    second[first[~under] + 1] = True
    u_m = under[mode]
    la = np.where(u_m, lu[mode], np.where(second, small[mode], big[mode]) + 0j)
    lb = np.where(u_m, np.conj(lu[mode]), np.where(second, big[mode], small[mode]) + 0j)
    r = mode.size
    blocks = np.ones((m, 2, 2), complex)
    blocks[:, 1, 0] = np.where(under, lu, big) / w
    blocks[:, 1, 1] = np.where(under, np.conj(lu), small) / w
    cond = float(np.max(np.linalg.cond(blocks))) if m else 1.0
    weight = np.where(u_m, 2.0, 1.0)
    if cond > eng.EIG_COND_LIMIT:
        return la, None, None, None, cond
    if factored:
        return (la, _OpenRight(m, mode, la), _OpenLeft(m, mode, lb / (lb - la), -1.0 / (lb - la)),
                weight, cond)
    cols = np.zeros((2 * m, r), complex)
    rows = np.zeros((r, 2 * m), complex)
    j = np.arange(r)
    cols[mode, j] = 1.0
    cols[m + mode, j] = la
    rows[j, mode] = lb / (lb - la)
    rows[j, m + mode] = -1.0 / (lb - la)
    return la, cols, rows, weight, cond


class _OpenRight:
    """Open-loop right eigenvectors ``e_q(n) + la e_q'(n)`` (2N, r) as an operator."""

    __array_ufunc__ = None          # ``C @ self`` -> __rmatmul__

    def __init__(self, m, mode, la):
        self.m, self.mode, self.la = m, mode, la
        self.shape = (2 * m, mode.size)

    def __rmatmul__(self, C):
        C = np.asarray(C)
        return C[..., self.mode] + C[..., self.m + self.mode] * self.la

    def toarray(self):
        return np.eye(self.shape[0]) @ self


class _OpenLeft:
    """The matching rows of X^-1 (r, 2N): ``yq`` at q(n), ``yv`` at q'(n)."""

    __array_ufunc__ = None

    def __init__(self, m, mode, yq, yv):
        self.m, self.mode, self.yq, self.yv = m, mode, yq, yv
        self.shape = (mode.size, 2 * m)

    def __matmul__(self, x):
        x = np.asarray(x)
        yq, yv = (self.yq, self.yv) if x.ndim == 1 else (self.yq[:, None], self.yv[:, None])
        return x[self.mode] * yq + x[self.m + self.mode] * yv

    def toarray(self):
        return self @ np.eye(self.shape[1])


def _secular_newton(lam, uv, rows):
    """Roots of ``h(mu) = 1 - sum_i uv_i / (mu - lambda_i)`` started at the first-order
    roots ``lambda_i + uv_i`` (i in ``rows``), by Newton on the pole-free form; O(N)
    per root and iteration.

    Returns ``(near, delta)`` (each root is ``lam[near] + delta``, ``near`` its nearest
    pole) or None if a root did not converge.
    """
    near = np.asarray(rows).copy()
    delta = uv[near].astype(complex)
    todo = np.arange(near.size)
    for _ in range(_NEWTON_ITERATIONS):
        if todo.size == 0:
            return near, delta
        left = []
        for s0 in range(0, todo.size, _ROW_BLOCK):
            idx = todo[s0:s0 + _ROW_BLOCK]
            o = near[idx]
            dl = delta[idx]
            d = (lam[o][:, None] - lam[None, :]) + dl[:, None]     # mu - lambda_k
            own = (np.arange(idx.size), o)
            d[own] = 1.0
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                q = uv[None, :] / d
                q[own] = 0.0
                s = q.sum(axis=1)
                s2 = (q / d).sum(axis=1)
                f = dl * (1.0 - s) - uv[o]
                df = 1.0 - s + dl * s2
                step = f / df
            if not np.all(np.isfinite(step)):
                return None
            dl = dl - step
            delta[idx] = dl
            done = (np.abs(step) <= 8.0 * EPS * np.abs(dl)) | \
                (np.abs(step) <= 1e-3 * EPS * np.abs(lam[o]))
            if np.any(done):   # is the origin still the nearest pole?
                ad = np.abs(d[done])
                ad[np.arange(ad.shape[0]), o[done]] = np.inf
                k = np.argmin(ad, axis=1)
                closer = ad[np.arange(k.size), k] < np.abs(dl[done])
                if np.any(closer):   # restart those from the nearer pole (no cancellation)
                    rr = np.flatnonzero(done)[closer]
                    kk = k[closer]
                    delta[idx[rr]] = (lam[o[rr]] - lam[kk]) + dl[rr]
                    near[idx[rr]] = kk
                    done[rr] = False
            left.append(idx[~done])
        todo = np.concatenate(left) if left else todo[:0]
    return None if todo.size else (near, delta)


class _ModalBasis:
    """The open-loop eigenbasis of all 2N poles (conjugates included) by its structure.

    Poles ``[la (N), lb (N)]``: mode n owns ``la[n]`` (the kept one: upper
    complex, or the large real root) and ``lb[n]`` (its conjugate, or the
    small real root). Column of pole l of mode n in X is
    ``e_q(n) + l e_q'(n)``; its row of ``Y = X^-1`` holds ``l' / (l' - l)`` at
    q(n) and ``-1 / (l' - l)`` at q'(n) (l' the partner). Products with X and
    Y cost O(N) per column, without forming either.
    """

    def __init__(self, w, zeta, lam0):
        m = w.size
        under = np.asarray(zeta) < 1.0
        counts = np.where(under, 1, 2)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        la = lam0[first]
        lb = np.where(under, np.conj(la), lam0[np.minimum(first + 1, lam0.size - 1)])
        self.m, self.la, self.lb = m, la, lb
        self.lam = np.concatenate([la, lb])
        self.yq = np.concatenate([lb / (lb - la), la / (la - lb)])
        self.yv = np.concatenate([-1.0 / (lb - la), -1.0 / (la - lb)])
        # the pole index of each pole's complex conjugate (itself if real)
        self.conj = np.arange(2 * m)
        iu = np.flatnonzero(under)
        self.conj[iu], self.conj[m + iu] = m + iu, iu
        # the poles whose roots are solved for: real ones and the upper of each pair
        self.rows = np.concatenate([np.arange(m), m + np.flatnonzero(~under)])

    def y_dot(self, b):
        """Y @ b, b (2N,)."""
        m = self.m
        bq, bv = b[:m], b[m:2 * m]
        return np.concatenate([bq, bq]) * self.yq + np.concatenate([bv, bv]) * self.yv

    def kx_dot(self, k):
        """k^T X, k (2N,)."""
        m = self.m
        kq, kv = k[:m], k[m:2 * m]
        return np.concatenate([kq + self.la * kv, kq + self.lb * kv])


def rank_one_eig(w, zeta, b, k, guess=None, info=None):
    """Eigen-data of ``A_ol + b k^T`` from the secular equation; None when not
    well conditioned.

    In the open-loop eigenbasis (closed form) ``A_cl = X (Lambda + u v^T) Y``.
    The eigenvalues mu of ``Lambda + u v^T`` solve
    ``h(mu) = 1 - sum_i u_i v_i / (mu - lambda_i) = 0``. Each root is written
    about its nearest pole, ``mu = lambda_i + delta`` (origin shift, as in
    LAPACK's dlaed4), and delta is found by Newton on the pole-free form
    ``f(delta) = delta (1 - sum_{k != i} u_k v_k / (lambda_i - lambda_k + delta))
    - u_i v_i``. Newton starts from the first-order roots ``lambda_i + u_i v_i``
    (one per kept pole: real ones and one of each conjugate pair): O(N^2) in
    all. Where that does not converge (a gain that moves poles far: root
    paths that collide) the start is a dense eigenvalue solver (O(N^3),
    ``guess`` if given), refined the same way. Because ``mu - lambda_i =
    delta`` is never formed by cancellation, the roots stay exact when the
    feedback moves a pole by less than eps |lambda| (a tiny gain: delta ~
    u_i v_i). Eigenvectors are ``(mu - Lambda)^-1 u`` (right) and
    ``v^T (mu - Lambda)^-1`` (left), exact for the roots. The result is
    certified by the condition number of that eigenbasis (two starts that
    found the same root give parallel eigenvectors: an infinite condition):
    None beyond ``EIG_COND_LIMIT``.

    ``info`` (a dict, optional) receives ``'roots'``: how the roots were
    started ('first-order start' or 'dense eigenvalue start').
    """
    lam0, X0, Y0, wt0, cond0 = open_loop_eig(w, zeta, factored=True)
    if X0 is None:
        return None
    basis = _ModalBasis(np.asarray(w, dtype=float), zeta, lam0)
    lam = basis.lam
    u = basis.y_dot(np.asarray(b, dtype=float))
    v = basis.kx_dot(np.asarray(k, dtype=float))
    uv = u * v
    info = {} if info is None else info
    # negligible feedback (poles move by < 1e-3 eps |lambda|, eigenvectors tilt by
    # < 1e-3 eps): the open-loop data are the closed loop's to rounding
    if np.linalg.norm(u) * np.linalg.norm(v) <= 1e-3 * EPS * float(np.min(np.abs(lam))):
        info["roots"] = "open loop (negligible feedback)"
        return lam0, X0, Y0, wt0, cond0
    res = _secular_newton(lam, uv, basis.rows)
    if res is not None:
        near, delta = res
        info["roots"] = "first-order start"
        out = _eigvecs(lam, u, v, near, delta, basis)
        if out is not None:
            return out
    info["roots"] = "dense eigenvalue start"
    return _rank_one_dense(lam, u, v, uv, basis, guess)


def _rank_one_dense(lam, u, v, uv, basis, guess):
    """The O(N^3) start: every root from a dense solver, refined on the secular form."""
    from ..control.closed_loop import check_finite_state_matrix

    mu = np.linalg.eigvals(check_finite_state_matrix(np.diag(lam) + np.outer(u, v))) \
        if guess is None else np.linalg.eigvals(check_finite_state_matrix(guess)).astype(complex)
    n = lam.size
    near = np.argmin(np.abs(mu[:, None] - lam[None, :]), axis=1)   # origin of each root
    own = np.arange(n)[None, :] == near[:, None]
    gap = lam[near][:, None] - lam[None, :]                       # exact 0 on `own`
    uv_own = uv[near]
    uv_other = np.where(own, 0.0, uv[None, :])
    delta = mu - lam[near]
    for _ in range(4):                                   # Newton on f(delta)
        d = np.where(own, 1.0, gap + delta[:, None])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = np.sum(uv_other / d, axis=1)
            f = delta * (1.0 - s) - uv_own
            df = 1.0 - s + delta * np.sum(uv_other / (d * d), axis=1)
            step = f / df
        ok = np.isfinite(step) & (np.abs(step) < 1e-6 * np.maximum(np.abs(mu), 1.0))
        delta = np.where(ok, delta - step, delta)
    split = conjugate_halves(lam[near] + delta)
    if split is None:
        return None
    keep = split[0]
    return _eigvecs(lam, u, v, near[keep], delta[keep], basis)


def conjugate_halves(mu):
    """(keep, weight): one root of each conjugate pair (weight 2) and the real ones
    (weight 1), or None when the roots ``mu`` do not pair (to 1e-12 relative)."""
    tol = 1e-12 * np.maximum(np.abs(mu), 1.0)
    real = np.abs(mu.imag) <= tol
    upper = mu.imag > tol
    if 2 * int(np.sum(upper)) + int(np.sum(real)) != mu.size:
        return None
    keep = real | upper
    return keep, np.where(upper[keep], 2.0, 1.0)


def _eigvecs(lam, u, v, near, delta, basis):
    """Eigen-data ``(mu, Xc, Yc, weight, cond)`` of the kept roots ``lam[near] + delta``
    (real ones and one of each conjugate pair); None if not well conditioned.

    ``Xc`` and ``Yc`` are kept factored (:class:`_RightVectors`, :class:`_LeftVectors`):
    products with them cost O(N) per root and column, and nothing of size
    (2N, r) beyond one array of ``|delta_j| / (mu_j - lambda_i)`` is formed.
    """
    n = lam.size
    mu = lam[near] + delta
    tol = 1e-12 * np.maximum(np.abs(mu), 1.0)
    real = np.abs(mu.imag) <= tol
    upper = mu.imag > tol
    if np.any(~real & ~upper) or 2 * int(np.sum(upper)) + int(np.sum(real)) != n:
        return None
    # eigenvectors: columns (mu_j - Lambda)^-1 u and rows v^T (mu_j - Lambda)^-1, each
    # scaled by |delta_j| = |mu_j - lambda_near| (<= 1 in modulus: no overflow when a
    # pole barely moves). P[j, i] = |delta_j| / (mu_j - lambda_i); R^T = u P, L = v P.
    # Row blocks keep the temporaries in cache; P is the one (r, 2N) array kept.
    r = near.size
    P = np.empty((r, n), complex)
    nrm = np.empty(r, complex)
    cn = np.empty(r)
    rsum = np.empty(r)
    col = np.zeros(n)
    colc = np.zeros(n)
    uv, au, av = u * v, np.abs(u), np.abs(v)
    au2 = au * au
    for s0 in range(0, r, _ROW_BLOCK):
        j = slice(s0, min(r, s0 + _ROW_BLOCK))
        o = near[j]
        d = (lam[o][:, None] - lam[None, :]) + delta[j][:, None]   # no cancellation
        d[np.arange(o.size), o] = delta[j]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            Pj = np.abs(delta[j])[:, None] / d
        if not np.all(np.isfinite(Pj)):     # a root exactly on a pole (uncoupled mode)
            return None
        P[j] = Pj
        A = np.abs(Pj)
        P2 = Pj * Pj
        nrm[j] = P2 @ uv                                 # l_j r_j (~ h'(mu_j))
        cn[j] = np.sqrt((A * A) @ au2)                   # column norms of R
        rsum[j] = A @ au
        with np.errstate(divide="ignore", invalid="ignore"):
            wl = cn[j] / np.abs(nrm[j])
        col += wl @ A
        colc += wl[upper[j]] @ A[upper[j]]
    if np.any(nrm == 0) or not np.all(np.isfinite(nrm)):
        return None
    weight = np.where(upper, 2.0, 1.0)
    # 1-norm condition of the whole eigenbasis (unit columns), as for the dense route:
    # the conjugate of a complex column (row) holds the same moduli at the conjugate
    # poles' places
    cond = float(np.max(rsum / cn) * np.max(av * col + (av * colc)[basis.conj]))
    if not np.isfinite(cond) or cond > eng.EIG_COND_LIMIT:
        return None
    mu_k = np.where(real, mu.real + 0j, mu)
    Xc, Yc = _RightVectors(basis, u, P), _LeftVectors(basis, v, P, nrm)
    # the norms above are a condition number only if Yc is Xc's inverse: two starts that
    # found the same root would break that. Check sum_j w_j Re(X_j Y_j) x = x for a
    # random x (O(N^2); any defect of Y X - I shows with probability 1)
    x = np.random.default_rng(12345).standard_normal(n)
    rec = np.real(Xc.dot(weight * (Yc @ x)))
    if not np.linalg.norm(rec - x) <= _PARTITION_TOL * max(cond, 1.0) * np.linalg.norm(x):
        return None
    return mu_k, Xc, Yc, weight, cond


class _RightVectors:
    """The closed-loop right eigenvectors ``X (u * P)^T`` (2N, r), factored."""

    __array_ufunc__ = None          # ``C @ self`` -> __rmatmul__

    def __init__(self, basis, u, P):
        self.basis, self.u, self.P = basis, u, P
        self.shape = (2 * basis.m, P.shape[0])

    def __rmatmul__(self, C):
        """C @ Xc for C (p, 2N)."""
        C = np.asarray(C)
        b, m = self.basis, self.basis.m
        Cq, Cv = C[..., :m], C[..., m:2 * m]
        CX = np.concatenate([Cq + Cv * b.la, Cq + Cv * b.lb], axis=-1)   # C X (open loop)
        return (CX * self.u) @ self.P.T

    def dot(self, xi):
        """Xc @ xi for xi (r,)."""
        b, m = self.basis, self.basis.m
        y = self.u * (self.P.T @ xi)                     # R xi (open-loop eigen-coordinates)
        return np.concatenate([y[:m] + y[m:], b.la * y[:m] + b.lb * y[m:]])

    def toarray(self):
        return np.eye(self.shape[0]) @ self


class _LeftVectors:
    """The matching rows ``(v * P / nrm) Y`` (r, 2N) of Xc^-1, factored."""

    __array_ufunc__ = None

    def __init__(self, basis, v, P, nrm):
        self.basis, self.v, self.P, self.nrm = basis, v, P, nrm
        self.shape = (P.shape[0], 2 * basis.m)

    def __matmul__(self, x):
        """Yc @ x for x (2N,) or (2N, k)."""
        x = np.asarray(x)
        b, m = self.basis, self.basis.m
        xq, xv = x[:m], x[m:2 * m]
        yq, yv = b.yq, b.yv
        if x.ndim == 2:
            yq, yv = yq[:, None], yv[:, None]
            vv, nrm = self.v[:, None], self.nrm[:, None]
        else:
            vv, nrm = self.v, self.nrm
        Yx = np.concatenate([xq, xq]) * yq + np.concatenate([xv, xv]) * yv   # Y x (open loop)
        return (self.P @ (vv * Yx)) / nrm

    def toarray(self):
        return self @ np.eye(self.shape[1])
