"""Closed-loop poles of a modal plant under SISO LTI feedback: the secular equation.

With proportional damping the plant from the actuator force to the signals
y_j the controller reads (displacement, velocity, acceleration of the
sensor) is a modal sum

    P_j(s) = D_j + sum_k b_k (c^q_jk + s c^v_jk) / ((s - l_k+)(s - l_k-)),

l_k+- = -zeta_k w_k +- j w_k sqrt(1 - zeta_k^2) (two real roots when
overdamped), and a controller ``K(s) = K_f(s) + g K_v(s)`` (fixed and
scanned part, each a small LTI system in pole-residue form
``K(s) = D + sum_l R_l / (s - p_l)``) closes the loop. The closed-loop poles
are the roots of the **secular equation**

    F(s) = 1 + K(s) . P(s) = 0,

a rational function whose poles are the open-loop poles ``o_i`` (modal and
controller). Each root is written about an origin pole, ``s = o_i + delta``,
and found by Newton's method on the pole-free form ``f(delta) = delta F(o_i +
delta)``: the singular term of F at o_i times delta is formed without
cancellation, so a root that barely moves (a tiny gain, a high mode) keeps
every digit of its displacement delta. All n roots are refined at once by
the Aberth-Ehrlich iteration (:meth:`SecularProblem.aberth`): O(modes) work
per root and iteration, vectorised over roots; no state matrix is formed.
A single root (the pole crossing the imaginary axis) is followed by Newton's
method on f (:meth:`SecularProblem.newton`).

Certificate: the closed loop has ``n = 2 m + n_c`` states, and F's roots are
its poles (an unobservable mode's pole is kept as the root delta = 0 of f).
:meth:`SecularProblem.poles` starts the iteration from the eigenvalues of a
*reduced* secular problem (the lowest :data:`CERTIFY_MODES` modes and the
controller, a small dense matrix) and from the open-loop poles of the other
modes, and accepts the result only when all n roots converged and are
pairwise distinct (farther apart than their accuracy): n distinct roots of
the degree-n characteristic polynomial are all of its roots. Converged: the
last Newton (Aberth) step below 1e-12 |s|, or below 1e-8 |s| once the steps
no longer shrink (rounding noise: the roots inside the cluster below) or the
iterations are spent, that step being the root's accuracy in the
distinctness test. A gain beside one solved starts from its roots and
anchors (:meth:`newton`); points on the real axis are summed in real arithmetic. Otherwise it
continues in the gain from 0 (:meth:`SecularProblem.locus`, steps halved
when the check fails) and reports failure (None) when that does not certify
either; callers then use the dense eigenvalues. One exception to
distinctness: inside a cluster of open-loop poles closer than
:data:`CLUSTER` (relative) - the small real poles of heavily overdamped
modes, which accumulate at -1/beta under Rayleigh damping - no method in
double precision resolves the individual roots; coincidences there are
accepted when the cluster lies clearly left of the imaginary axis (it
cannot decide stability) - but never two exactly real roots on the same
spot: the secular function of a real plant is real on the real axis, so in
an arithmetic that keeps it exactly real two real approximations cannot
leave the axis to form the complex pair they may stand for. Such merged
real pairs are pushed off the axis (+-j h) before the Aberth step
(:meth:`SecularProblem._off_axis`), and are not certified until they split.

Not applicable (see :func:`secular_problem`): sampled loops, plants without
modal form, rigid-body or critically damped modes (a double open-loop
pole), defective controller realisations.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ._secular_real import COMPLEX_ENTRIES, complex_sums, modal_sums_complex, modal_sums_real
from ._secular_shared import serialised, shared

__all__ = ["CERTIFY_MODES", "STACKED_STATES", "SecularProblem", "damping_is_proportional",
           "modal_sums_complex", "modal_sums_real", "secular_problem"]

EPS = float(np.finfo(float).eps)
#: modes of the reduced secular problem whose dense eigenvalues start Newton
CERTIFY_MODES = 60
_CHUNK = 512
#: entries (roots x points) of one block of the Aberth sums: the modal sums' cache-sized
#: complex block (:data:`._secular_real.COMPLEX_ENTRIES`)
_BLOCK_ENTRIES = COMPLEX_ENTRIES
#: open-loop poles closer than this (relative) form a cluster whose roots are not resolved
CLUSTER = 1e-6
CLUSTER_REACH = 10.0  #: a root this many cluster radii from such a cluster is inside it
#: states up to which :meth:`SecularProblem.stacked_poles` (one stacked dense eigenvalue
#: call for all gains) starts the roots of a root locus (above: continuation in g)
STACKED_STATES = 40


def damping_is_proportional(model, modes=None, rtol: float = 1e-9) -> bool:
    """Whether the model's damping is diagonal in its modes (the modal plant is exact).

    Rayleigh and modal damping are; a general damping matrix C (e.g. of a
    :class:`~beamavc.MatrixModel`) is when ``V^T C V`` is diagonal to ``rtol``
    (relative to its largest entry).

    Parameters
    ----------
    model : StructuralModel
    modes : Modes, optional
        The mode shapes to test with (default all modes of the model).
    rtol : float
        Relative tolerance on the off-diagonal part [-].
    """
    from .._arrays import as_dense
    from ..models.matrix import MatrixDamping

    damping = getattr(model, "damping", None)
    if not isinstance(damping, MatrixDamping):
        return True

    from ..models.modal import require_complete

    modes = model.modes() if modes is None else modes
    V = np.asarray(require_complete(modes, "testing a damping matrix C for proportionality "
                                           "(V^T C V diagonal)"), dtype=float)
    Cm = V.T @ (as_dense(damping.matrix) @ V)
    off = Cm - np.diag(np.diag(Cm))
    scale = float(np.max(np.abs(Cm))) if Cm.size else 0.0
    return bool(scale == 0.0 or float(np.max(np.abs(off))) <= rtol * scale)


def _block_rows(width: int) -> int:
    """Rows of a block of at most :data:`_BLOCK_ENTRIES` entries of ``width`` columns."""
    return max(1, _BLOCK_ENTRIES // max(int(width), 1))


def _cauchy_sums(s, points, skip):
    """``sum_{k != skip_i} 1 / (s_i - points_k)`` per point s_i, in cache-sized blocks."""
    out = np.empty(s.size, complex)
    rows = _block_rows(points.size)
    with np.errstate(divide="ignore", invalid="ignore"):
        for c0 in range(0, s.size, rows):
            r = 1.0 / (s[c0:c0 + rows, None] - points[None, :])
            r[np.arange(r.shape[0]), skip[c0:c0 + rows]] = 0.0
            out[c0:c0 + rows] = r.sum(axis=1)
    return out


def _mm(a, b):
    """a @ b for a tall a and a thin b, without BLAS."""
    return np.einsum("nm,mj->nj", a, b)


def _pole_residue(sys, ny: int):
    """(poles (n,), residues (n, ny), feedthrough (ny,)) of a 1-output system, or None."""
    if sys is None:
        return np.zeros(0, complex), np.zeros((0, ny), complex), np.zeros(ny)
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float)
    C = np.asarray(sys.C, dtype=float)
    D = np.asarray(sys.D, dtype=float)[0]
    if A.size == 0:
        return np.zeros(0, complex), np.zeros((0, ny), complex), D
    p, V = np.linalg.eig(A)
    if not np.all(np.isfinite(V)) or np.linalg.cond(V) > 1e8:
        return None
    R = (C[0] @ V)[:, None] * np.linalg.solve(V, B.astype(complex))
    return p, R, D


def secular_problem(kernel):
    """The :class:`SecularProblem` of a loop kernel, or the reason there is none.

    Parameters
    ----------
    kernel : Kernel
        ``loop.kernel`` of a SISO :class:`~beamavc.control.FeedbackLoop`.

    Returns
    -------
    (SecularProblem or None, str)
        The problem (None when not applicable) and a reason ('' when it is).
        One per kernel, and the same for kernels of the same data (plant rows,
        modes and controllers, in the same thread; the last few: :mod:`._secular_shared`), so
        that a loop rebuilt on the same model and controller starts from the
        certified roots of the gains already solved.
    """
    cache = getattr(kernel, "__dict__", {})
    if "_secular_problem" not in cache:
        out = _secular_problem(kernel)
        if hasattr(kernel, "__dict__"):          # one problem per kernel (its root cache)
            kernel.__dict__["_secular_problem"] = out
        return out
    return cache["_secular_problem"]


def _secular_problem(kernel):
    if kernel.is_discrete:
        return None, "sampled loop (z-domain poles: dense eigenvalues)"
    if not kernel.modal:
        return None, "no modal plant (dense eigenvalues)"
    w, z = kernel.omega, kernel.zeta
    if w.size == 0 or np.any(w <= 0) or np.any(np.abs(z - 1.0) < 1e-6):
        return None, "rigid-body or critically damped mode (double open-loop pole)"
    m = w.size
    ny = kernel.C.shape[0]
    f = _pole_residue(kernel.fixed, ny)
    v = _pole_residue(kernel.variable, ny)
    if f is None or v is None:
        return None, "defective controller realisation"
    C, fx, vr = kernel.C, kernel.fixed, kernel.variable
    return shared((w, z, kernel.b, C, kernel.D, fx, vr), lambda: SecularProblem(
        w, z, kernel.b, C[:, :m], C[:, m:], kernel.D[:, 0], f, v, fx, vr)), ""


class SecularProblem:
    """Roots of ``1 + (K_f(s) + g K_v(s)) . P(s) = 0`` (see the module docstring).

    Parameters
    ----------
    omega : ndarray
        Natural frequencies w_k [rad/s] (> 0) of the m modes.
    zeta : ndarray
        Damping ratios zeta_k [-].
    b : ndarray
        Modal input b_k (mode shapes at the actuator, force -> modal force).
    Cq, Cv : ndarray
        (ny, m) modal output rows of the signals on q and q'.
    D : ndarray
        (ny,) feedthrough of the plant's signals (acceleration).
    fixed, variable : tuple
        Pole-residue data (poles, residues, feedthrough) of K_f and K_v.
    fixed_ss, variable_ss : StateSpace or None
        The same controllers as state spaces (for the reduced dense problem).
    """

    def __init__(self, omega, zeta, b, Cq, Cv, D, fixed, variable, fixed_ss, variable_ss):
        w = np.asarray(omega, dtype=float)
        z = np.asarray(zeta, dtype=float)
        m = w.size
        under = z < 1.0
        rad = np.sqrt(np.abs(1.0 - z * z))
        big = -w * (z + rad)                              # overdamped: the large root
        lp = np.where(under, -z * w + 1j * w * rad, w * w / np.where(under, 1.0, big))
        lm = np.where(under, -z * w - 1j * w * rad, big + 0j)
        self.m, self.omega, self.zeta = m, w, z
        self.lp, self.lm = lp.astype(complex), lm.astype(complex)
        b = np.asarray(b, dtype=float)
        self.bq = b[:, None] * np.asarray(Cq, dtype=float).T      # (m, ny)
        self.bv = b[:, None] * np.asarray(Cv, dtype=float).T
        self._bqv = np.hstack([self.bq, self.bv]).astype(complex)  # (m, 2 ny)
        # its columns that are not zero (a velocity signal has bq = 0: half the products)
        self._cols = np.flatnonzero(np.any(self._bqv != 0, axis=0))
        self._bqv_nz = np.ascontiguousarray(self._bqv[:, self._cols])
        self.D = np.asarray(D, dtype=float)
        pf, Rf, Df = fixed
        pv, Rv, Dv = variable
        self.cpoles = np.concatenate([pf, pv]).astype(complex)
        self.cres = np.vstack([Rf, Rv]).astype(complex)            # (nc, ny)
        self.cvar = np.concatenate([np.zeros(pf.size, bool), np.ones(pv.size, bool)])
        self.Df, self.Dv = Df, Dv
        self.n_controller = self.cpoles.size
        nc = self.n_controller
        # the origins: l_k+ (0..m-1), l_k- (m..2m-1), controller poles (2m..)
        self.origin = np.concatenate([self.lp, self.lm, self.cpoles])
        self.partner = np.concatenate([self.lm, self.lp, np.full(nc, np.nan + 0j)])
        self.omode = np.concatenate([np.arange(m), np.arange(m), np.full(nc, -1)])
        self.octrl = np.concatenate([np.full(2 * m, -1), np.arange(nc)])
        self.n = 2 * m + nc
        self.fixed_ss, self.variable_ss = fixed_ss, variable_ss
        self.has_fixed = fixed_ss is not None and bool(pf.size or np.any(Df))
        self._b, self._Cq, self._Cv = b, np.asarray(Cq, float), np.asarray(Cv, float)

    # ------------------------------------------------------------ the secular function
    def evaluate(self, delta, oidx, g, slopes: bool = False):
        """``f(delta) = delta F(o + delta)`` and ``f'`` for roots about origins ``oidx``.

        Parameters
        ----------
        delta : ndarray of complex
            Displacements of the roots from their origins [rad/s].
        oidx : ndarray of int
            Index of each root's origin in :attr:`origin`.
        g : float or ndarray
            The scanned gain (or one per root).
        slopes : bool
            Also return ``df/dg`` and ``df'/dg`` at these points: the controller
            ``K_f + g K_v`` enters F linearly, so ``f`` at a fixed point is affine in
            g and one evaluation gives the Newton step of every gain there (see
            :meth:`newton`'s anchors).

        Returns
        -------
        f, df : ndarray of complex
            The pole-free secular function and its derivative in s
            (and ``f1, d1`` with ``slopes``).
        """
        delta = np.asarray(delta, dtype=complex)
        o = self.origin[oidx]
        s = o + delta
        n = s.size
        md = self.omode[oidx]
        rows = np.flatnonzero(md >= 0)
        cols = md[rows]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            TB, TdB = self._modal_sums(s, md)
            ny = self.bq.shape[1]
            Tq, Tv = TB[:, :ny], TB[:, ny:]
            Tdq, Tdv = TdB[:, :ny], TdB[:, ny:]
            P = self.D[None, :] + Tq + s[:, None] * Tv                            # (n, ny)
            Pd = Tdq + Tv + s[:, None] * Tdv
            O = np.zeros_like(P)
            Od = np.zeros_like(P)
            if rows.size:
                q = 1.0 / (s[rows] - self.partner[oidx[rows]])
                num = self.bq[cols] + s[rows, None] * self.bv[cols]
                O[rows] = num * q[:, None]
                Od[rows] = self.bv[cols] * q[:, None] - O[rows] * q[:, None]
            # g: one gain, or one per root (the roots of many gains at once)
            gr = np.broadcast_to(np.asarray(g, dtype=float), (n,))[:, None]      # (n, 1)
            Kr = (self.Df + gr * self.Dv).astype(complex)                        # (n, ny)
            K1 = np.broadcast_to(self.Dv, (n, ny)).astype(complex)   # d/dg of the rows
            Krd, Kd1 = np.zeros_like(Kr), np.zeros_like(Kr)
            Q, Q1 = np.zeros_like(Kr), np.zeros_like(Kr)
            if self.n_controller:
                Ti = 1.0 / (s[:, None] - self.cpoles[None, :])
                crow = np.flatnonzero(self.octrl[oidx] >= 0)
                ccol = self.octrl[oidx[crow]]
                Ti[crow, ccol] = 0.0
                mult = np.where(self.cvar[None, :], gr, 1.0)                     # (n, nc)
                Ti2 = Ti * Ti
                Kr += _mm(Ti * mult, self.cres)
                Krd = -_mm(Ti2 * mult, self.cres)
                Q[crow] = mult[crow, ccol][:, None] * self.cres[ccol]
                vr = self.cvar
                K1 += _mm(Ti[:, vr], self.cres[vr])
                Kd1 = -_mm(Ti2[:, vr], self.cres[vr])
                Q1[crow] = np.where(vr[ccol, None], self.cres[ccol], 0.0)
            # every row product at once: (Kr, Krd, Q[, K1, Kd1, Q1]) x (P, O, Pd, Od)
            rows_k = [Kr, Krd, Q, K1, Kd1, Q1] if slopes else [Kr, Krd, Q]
            M = np.einsum("knj,lnj->kln", np.stack(rows_k), np.stack([P, O, Pd, Od]))
            (KrP, KrO, KrPd, KrOd), (KrdP, KrdO, _, _), (QP, _, QPd, _) = M[0], M[1], M[2]
            G = 1.0 + KrP
            f = delta * G + KrO + QP
            df = G + delta * (KrdP + KrPd) + KrdO + KrOd + QPd
            if not slopes:
                return f, df
            (K1P, K1O, K1Pd, K1Od), (Kd1P, Kd1O, _, _), (Q1P, _, Q1Pd, _) = M[3], M[4], M[5]
            f1 = delta * K1P + K1O + Q1P
            d1 = K1P + delta * (Kd1P + K1Pd) + Kd1O + K1Od + Q1Pd
        return f, df, f1, d1

    def affine(self, delta, oidx):
        """``f`` and ``f'`` at fixed points as functions of the gain: (f0, f1, d0, d1)
        with ``f = f0 + g f1`` and ``f' = d0 + g d1`` (:meth:`evaluate` at g = 0 with
        its slopes)."""
        f0, d0, f1, d1 = self.evaluate(delta, oidx, 0.0, slopes=True)
        return f0, f1, d0, d1

    def _modal_sums(self, s, md):
        """``sum_k T_k(s) [bq_k, bv_k]`` and the same with ``dT_k/ds``, (n, 2 ny) each.

        ``T_k = 1 / ((s - l_k+)(s - l_k-))`` in its factored form, the term of
        each root's own mode ``md`` (-1: none) left out, in cache-sized blocks,
        the products only with the columns that are not zero; points exactly on
        the real axis in real arithmetic (:mod:`._secular_real`).
        """
        n = s.size
        w = self._bqv.shape[1]
        cols, B = self._cols, self._bqv_nz
        TB = np.zeros((n, w), complex)
        TdB = np.zeros((n, w), complex)
        real = (s.imag == 0) & self.__dict__.get("_real_axis", True)
        r, c = np.flatnonzero(real), np.flatnonzero(~real)
        if r.size:
            TB[r[:, None], cols], TdB[r[:, None], cols] = modal_sums_real(self, s.real[r],
                                                                          md[r])
        if c.size:
            TB[c[:, None], cols], TdB[c[:, None], cols] = modal_sums_complex(self, s[c],
                                                                             md[c], B)
        return TB, TdB

    @serialised
    def newton(self, delta, oidx, g, max_iter: int = 40, avoid=None, anchors=None,
               stall: bool = False, anchor_error=None):
        """Newton's method on ``f`` from ``delta`` (vectorised over roots).

        ``g``: the gain, or one per root (roots of several gains at once).

        ``avoid`` (optional, per root, nan = none): a root already found
        that this one must not converge to; Newton then runs on the deflated
        ``f / (s - avoid)`` (splits two trackers that meet on the real axis).

        ``anchors`` (optional): per root the point of its last evaluation, the
        gain there, and f, f' with their gain slopes at it (f is affine in g at a
        fixed point, :meth:`evaluate` with ``slopes``; the ``_anchors`` a previous
        call left, at another gain). A root whose Newton step from its anchor at
        ``g`` - known without evaluating anything - is certified by Kantorovich's bound
        to land within the tolerance of a root (:func:`~._secular_bounds.certified_hold`:
        ``|f''|`` bounded on a disc about the anchor, one O(modes) pass per anchor) is
        converged there (the step applied, its certified error its accuracy); only the
        others are iterated. Each call leaves the anchors of its roots in ``_anchors``.

        ``stall``: a root whose step is below 1e-8 |s| and no longer shrinking (at
        least half the last one: rounding noise, the roots inside the cluster of
        overdamped poles) is converged at once instead of after ``max_iter`` steps
        (the rule :meth:`aberth` uses). ``anchor_error`` (with ``stall`` and
        ``anchors``): per root its last step at the anchors' gain, the step the first
        one here is compared with (a root certified there at the rounding level needs
        one evaluation here, not two).

        Returns
        -------
        delta : ndarray
            The refined displacements.
        converged : ndarray of bool
            Per root: the last step was below 1e-12 |s| (1e-8 after
            ``max_iter`` steps, where rounding stalls the iteration).
        """
        delta = np.array(delta, dtype=complex)
        oidx = np.asarray(oidx)
        n = delta.size
        scale = np.maximum(np.abs(self.origin[oidx]), 1e-300)
        conv = np.zeros(n, bool)
        last = np.full(n, np.inf)
        prev_step = np.full(n, np.inf)        # the step before (for ``stall``)
        if stall and anchors is not None and anchor_error is not None:
            prev_step = np.where(anchors[3], np.asarray(anchor_error, dtype=float), np.inf)
        per_root = np.ndim(g) > 0                  # one gain per root (many gains at once)
        # anchors: per root its last evaluated point, the gain there, and (f, df/dg, f',
        # df'/dg) at it: f(g') = f + (g' - g) df/dg exactly (affine in g)
        point, at = delta.copy(), np.zeros(n)
        parts, valid = np.zeros((4, n), complex), np.zeros(n, bool)
        if anchors is not None:
            from ._secular_bounds import certified_hold
            a_point, a_at, a_parts, a_valid = anchors
            tol = 1e-12 * np.maximum(np.abs(self.origin[oidx] + a_point), 1e-6 * scale)
            held, new, err = certified_hold(self, anchors, oidx, g, tol)
            err = np.maximum(err, EPS * np.abs(self.origin[oidx] + new))
            delta[held], conv[held], last[held] = new[held], True, err[held]
            point[held], at[held], valid[held] = a_point[held], a_at[held], True
            parts[:, held] = a_parts[:, held]
        for _ in range(max_iter):
            idx = np.flatnonzero(~conv)
            if idx.size == 0:
                break
            gi = g[idx] if per_root else g
            f, df, f1, d1 = self.evaluate(delta[idx], oidx[idx], gi, slopes=True)
            point[idx], at[idx], valid[idx] = delta[idx], gi, True
            parts[:, idx] = f, f1, df, d1
            with np.errstate(all="ignore"):
                if avoid is not None:
                    a = avoid[idx]
                    sa = self.origin[oidx[idx]] + delta[idx] - a
                    df = np.where(np.isnan(a), df, df - f / sa)
                step = np.where(f == 0, 0.0, f / df)
            ok = np.isfinite(step)
            delta[idx[ok]] -= step[ok]
            size = np.abs(step)
            s = np.abs(self.origin[oidx[idx]] + delta[idx])
            tol = 1e-12 * np.maximum(s, 1e-6 * scale[idx])
            prev = prev_step[idx]
            last[idx] = np.where(ok, size, np.inf)
            prev_step[idx] = last[idx]
            done = ok & (size <= tol)
            if stall:
                done |= ok & (size <= 1e4 * tol) & (size >= 0.5 * prev)
            conv[idx[done]] = True
        s = np.abs(self.origin[oidx] + delta)
        conv |= last <= 1e-8 * np.maximum(s, 1e-6 * scale)
        self._last_error = np.where(np.isfinite(last), last, np.inf)
        self._anchors = (point, at, parts, valid)
        return delta, conv

    def roots(self, delta, oidx) -> np.ndarray:
        """The roots ``o + delta`` [rad/s]."""
        return self.origin[np.asarray(oidx)] + np.asarray(delta)

    def nearest_origin(self, s) -> np.ndarray:
        """Index of the origin pole nearest each point s (the origin of a root there)."""
        s = np.asarray(s, dtype=complex)
        out = np.empty(s.size, int)
        for i in range(0, s.size, 256):
            d = np.abs(s[i:i + 256, None] - self.origin[None, :])
            out[i:i + 256] = np.argmin(d, axis=1)
        return out

    # ------------------------------------------------------------ pole sets
    def open_loop(self):
        """(delta, oidx) of the closed loop at g = 0 without fixed part: the origins."""
        return np.zeros(self.n, complex), np.arange(self.n)

    def _reduced_matrix(self, g: float, r: int) -> np.ndarray:
        from .closed_loop import closed_loop_state_matrix, parallel

        w, z = self.omega[:r], self.zeta[:r]
        A = np.zeros((2 * r, 2 * r))
        i = np.arange(r)
        A[i, r + i] = 1.0
        A[r + i, i] = -w * w
        A[r + i, r + i] = -2.0 * z * w
        B = np.concatenate([np.zeros(r), self._b[:r]])[:, None]
        C = np.hstack([self._Cq[:, :r], self._Cv[:, :r]])
        D = self.D[:, None]
        return closed_loop_state_matrix((A, B, C, D), parallel(self.fixed_ss,
                                                               self.variable_ss, g))

    def _duplicates(self, s, err=None) -> np.ndarray:
        """(k, 2) index pairs (i, j), i > j, of roots closer than their accuracy.

        ``err``: per root, the size of its last correction (default 1e-9 |s|);
        two roots coincide when their distance is below ten times the sum
        of their errors plus 8 eps |s|. Each root is compared with its
        nearest other root (two on the same spot included, whichever the
        k-d tree lists first), every close pair reported once. Excused:
        pairs inside a cluster of open-loop poles tighter than
        :data:`CLUSTER` (relative) well left of the imaginary axis (or within
        :data:`CLUSTER_REACH` times that radius of two origins that close), unless
        the two are exactly real and on the same spot (see the module
        docstring).
        """
        return self._close_pairs(s, err)[0]

    def _close_pairs(self, s, err=None):
        """(pairs, seen): :meth:`_duplicates`, and per pair whether it is its larger
        index's nearest root (the pairs :meth:`_settle` re-solves; the others, where
        the nearest relation is not mutual, only certify)."""
        from scipy.spatial import cKDTree

        none = np.zeros((0, 2), int), np.zeros(0, bool)
        if s.size < 2:
            return none
        err = 1e-9 * np.abs(s) if err is None else np.asarray(err, dtype=float)
        if s.size <= 64:                  # small: every distance (no tree to build)
            D = np.abs(s[:, None] - s[None, :])
            np.fill_diagonal(D, np.inf)
            j = np.argmin(D, axis=1)
            dj = D[np.arange(s.size), j]
        else:
            d, nn = cKDTree(np.column_stack([s.real, s.imag])).query(
                np.column_stack([s.real, s.imag]), k=2)
            # two roots on the same spot: either may come first (the root itself second)
            j = np.where(nn[:, 0] == np.arange(s.size), nn[:, 1], nn[:, 0])
            dj = d[:, 1]
        close = np.flatnonzero(dj <= 10.0 * (err + err[j]) + 8 * EPS * np.abs(s))
        if close.size == 0:
            return none
        jc = j[close]
        # each pair once, as (larger, smaller) index: unique int64 keys (a 1-D sort)
        key, inv = np.unique(np.maximum(close, jc).astype(np.int64) * s.size
                             + np.minimum(close, jc), return_inverse=True)
        pairs = np.column_stack([key // s.size, key % s.size])
        seen = np.zeros(pairs.shape[0], bool)
        seen[np.ravel(inv)[close > jc]] = True
        i, j = pairs[:, 0], pairs[:, 1]
        dj = np.abs(s[i] - s[j])
        tree = self._origin_tree()
        r = CLUSTER * np.abs(s[i])
        # a crowd: at least two open-loop poles within r (closed ball) of the root - the
        # second-nearest pole's distance (cheaper than counting the ball's members), or
        # two that close within CLUSTER_REACH r (a cluster's roots leave the axis farther)
        d2, j2 = tree.query(np.column_stack([s[i].real, s[i].imag]), k=2, distance_upper_bound=
                            float(np.nextafter(CLUSTER_REACH * r.max(), np.inf)))
        o2, d2 = self.origin[np.where(np.isfinite(d2[:, 1:]), j2, 0)], d2[:, 1]
        crowd = (d2 <= r) | ((np.abs(o2[:, 0] - o2[:, 1]) <= r) & (d2 <= CLUSTER_REACH * r))
        # ... but not two exactly real roots on the same spot (a complex pair may be
        # lost: :meth:`_off_axis` splits them for the Aberth step)
        real_double = (dj == 0) & (s[i].imag == 0)
        excused = (crowd & (dj <= r) & (s[i].real < -1e-3 * np.abs(s[i]))
                   & ~real_double)
        return pairs[~excused], seen[~excused]

    def _origin_tree(self):
        from scipy.spatial import cKDTree

        if getattr(self, "_otree", None) is None:
            self._otree = cKDTree(np.column_stack([self.origin.real, self.origin.imag]))
        return self._otree

    def _distinct(self, s, err=None) -> bool:
        """No two roots closer than their accuracy (see :meth:`_duplicates`)."""
        return self._duplicates(s, err).shape[0] == 0

    def aberth(self, delta, oidx, g: float, max_iter: int = 400, done=None, error=None):
        """All roots at once by the Aberth-Ehrlich iteration (vectorised, O(n) per root).

        The characteristic function is ``chi(s) = F(s) prod_k (s - o_k)``
        (a polynomial of degree :attr:`n` up to a constant, never formed);
        its logarithmic derivative is ``f'/f + sum_{k != i} 1 / (s - o_k)``
        for a root about origin o_i, and each root is corrected by
        ``N / (1 - N sum_{j != i} 1 / (s_i - s_j))``, N the Newton step of
        chi. The repulsion term keeps two approximations from converging to
        the same root (a pair meeting on the real axis splits).

        ``done`` (optional, per root): roots already converged (by Newton,
        their last corrections ``error``); they are held fixed and only repel
        the others, which the iteration then refines.

        Returns
        -------
        delta : ndarray
            The refined displacements.
        converged : ndarray of bool
            Per root: the last correction was below 1e-12 |s| (1e-8 after
            ``max_iter`` steps, where rounding stalls the iteration).
        """
        delta = np.array(delta, dtype=complex)
        oidx = np.asarray(oidx)
        n = delta.size
        scale = np.maximum(np.abs(self.origin[oidx]), 1e-300)
        conv = np.zeros(n, bool) if done is None else np.array(done, bool)
        last = np.full(n, np.inf)
        if done is not None:
            last[conv] = np.asarray(error, dtype=float)[conv]
        for _ in range(max_iter):
            idx = np.flatnonzero(~conv)
            if idx.size == 0:
                break
            s_all = self.roots(delta, oidx)
            corr = np.empty(idx.size, complex)
            for c0 in range(0, idx.size, _CHUNK):
                sub = idx[c0:c0 + _CHUNK]
                f, df = self.evaluate(delta[sub], oidx[sub], g)
                s = s_all[sub]
                with np.errstate(all="ignore"):
                    lg = df / f + _cauchy_sums(s, self.origin, oidx[sub])
                    N = 1.0 / lg
                    cc = N / (1.0 - N * _cauchy_sums(s, s_all, sub))
                corr[c0:c0 + _CHUNK] = np.where(f == 0, 0.0, cc)
            ok = np.isfinite(corr)
            delta[idx[ok]] -= corr[ok]
            size = np.abs(corr)
            sa = np.maximum(np.abs(self.origin[oidx[idx]] + delta[idx]), 1e-6 * scale[idx])
            # converged: a tiny correction, or one at rounding level that stopped shrinking
            stalled = (size <= 1e-9 * sa) & (size >= 0.5 * last[idx])
            last[idx] = np.where(ok, size, np.inf)
            conv[idx[ok & ((size <= 1e-12 * sa) | stalled)]] = True
        s = np.abs(self.origin[oidx] + delta)
        conv |= last <= 1e-8 * np.maximum(s, 1e-6 * scale)
        self._last_error = np.where(np.isfinite(last), last, np.inf)
        return delta, conv

    def refine(self, delta, oidx, g: float, done=None, error=None):
        """All roots from the starts ``delta``; (delta, certified).

        Certified: every root converged and no two coincide (then they are
        all :attr:`n` closed-loop poles). ``done``/``error``: roots already
        converged (see :meth:`aberth`).
        """
        delta, conv = self.aberth(delta, oidx, g, done=done, error=error)
        return delta, bool(conv.all() and self._distinct(self.roots(delta, oidx),
                                                         self._last_error))

    @serialised
    def poles(self, g: float, certify_modes: int = CERTIFY_MODES):
        """All closed-loop poles at gain g, certified, or None.

        Newton on the full secular equation from the eigenvalues of the
        reduced secular problem (lowest ``certify_modes`` modes + controller)
        and the open-loop poles of the other modes; accepted when all
        :attr:`n` roots converged and are distinct (see the module
        docstring). Falls back to continuation in g from 0.

        Returns
        -------
        (ndarray, ndarray) or None
            (delta, oidx) of the n roots, or None when not certified.
        """
        g = float(g)
        cache = self.__dict__.setdefault("_cache", {})
        if g in cache:
            return cache[g]
        if g == 0.0:
            out = self.start()
        else:
            out = self._from_nearby(g, cache)
            if out is None:
                out = self._direct(g, certify_modes)
            if out is not None:       # f at the roots' last points, for a gain nearby
                self.__dict__.setdefault("_anchor_cache", {})[g] = (self._anchors,
                                                                    self._last_error)
            if out is None:
                path = self.locus(np.array([0.0, g]))
                out = None if path is None else path[-1]
        self.remember(g, out)
        return out

    def _from_nearby(self, g: float, cache, span: float = 0.05):
        """Newton from the certified roots at the nearest remembered gain within a factor
        exp(``span``) of g (a margin check just beside a computed gain), or None; the
        same certificate as :meth:`_direct` (all converged, pairwise distinct)."""
        near = [k for k, v in cache.items()
                if v is not None and k > 0 and abs(np.log(g / k)) <= span]
        if not near:
            return None
        g0 = min(near, key=lambda k: abs(np.log(g / k)))
        delta, oidx = cache[g0]
        # the anchors of g0's solve (f is affine in g at a fixed point): the roots whose
        # step at g is known below the tolerance without an evaluation are held
        anchors, error = self.__dict__.get("_anchor_cache", {}).get(g0, (None, None))
        new, ok = self._settle(delta, oidx, g, every_root=False, stall=True,
                               anchors=anchors, anchor_error=error)
        return (new, oidx) if ok else None

    def remember(self, g: float, roots) -> None:
        """Keep certified roots (delta, oidx) at gain g for :meth:`poles` (last 8 gains)."""
        cache = self.__dict__.setdefault("_cache", {})
        if len(cache) >= 8:
            self.__dict__.get("_anchor_cache", {}).pop(next(iter(cache)), None)
            cache.pop(next(iter(cache)))
        cache[float(g)] = roots

    def start(self):
        """(delta, oidx) at g = 0 (the open loop with the fixed part closed), or None."""
        return self._direct(0.0, CERTIFY_MODES) if self.has_fixed else self.open_loop()

    def _direct(self, g: float, certify_modes: int):
        """Reduced dense start + Newton on the full equation + the distinctness check."""
        r = min(self.m, int(certify_modes))
        mu = sla.eigvals(self._reduced_matrix(g, r), check_finite=False)
        m = self.m
        rest = np.concatenate([np.arange(r, m), m + np.arange(r, m)])
        own = np.concatenate([np.arange(r), m + np.arange(r), 2 * m + np.arange(self.n_controller)])
        d = np.abs(mu[:, None] - self.origin[own][None, :])
        oi = own[np.argmin(d, axis=1)] if own.size else own   # r = 0, static: no roots
        oidx = np.concatenate([oi, rest])
        delta = np.concatenate([mu - self.origin[oi], np.zeros(rest.size, complex)])
        # 6 Newton steps: from the reduced problem's start a root settles in 3-5 or not
        # at all (inside the cluster at -1/beta, left to the Aberth iteration)
        out, ok = self._settle(delta, oidx, g, newton_iter=6, stall=True)
        if not ok and self.__dict__.get("_real_axis", True):
            with complex_sums(self):            # once more in complex arithmetic
                out, ok = self._settle(delta, oidx, g, newton_iter=6, stall=True)
        return (out, oidx) if ok else None

    @serialised
    def stacked_poles(self, gains):
        """All closed-loop poles at many gains at once (a small problem): :meth:`_direct`
        vectorised over the gains, with every mode in the dense problem.

        The eigenvalues of the closed-loop matrices of all gains in one stacked
        call (the matrix is affine in g, ``A_0 + (g / h) (A_h - A_0)``, unless a
        feedthrough makes the algebraic loop depend on g: then each is formed),
        each mapped to its nearest origin, Newton on the full secular equation
        for the roots of every gain together (6 steps, as :meth:`_direct`), and per
        gain the certificate of :meth:`refine` (every root converged, no two
        coincide). O(G n^3) for the eigenvalues: for :data:`STACKED_STATES` states
        and fewer.

        Parameters
        ----------
        gains : array_like
            The gains (>= 0), any order.

        Returns
        -------
        delta, oidx : ndarray
            (G, n) displacements and origin indices of the roots of each gain.
        certified : ndarray of bool
            (G,) per gain: its n roots are certified (else use :meth:`poles`).
        """
        g = np.asarray(gains, dtype=float).ravel()
        m, n, G = self.m, self.n, g.size
        h = float(g.max()) if G and g.max() > 0 else 1.0
        A0 = self._reduced_matrix(0.0, m)
        if float(np.dot(self.Dv, self.D)) == 0.0:      # no gain in the algebraic loop
            dA = self._reduced_matrix(h, m) - A0
            A = A0[None] + (g / h)[:, None, None] * dA[None]
        else:
            A = np.stack([self._reduced_matrix(float(x), m) for x in g]) if G else \
                np.zeros((0, n, n))
        mu = np.linalg.eigvals(A) if G else np.zeros((0, n), complex)
        oidx = np.argmin(np.abs(mu[:, :, None] - self.origin[None, None, :]), axis=2)
        delta, conv = self.newton((mu - self.origin[oidx]).ravel(), oidx.ravel(),
                                  np.repeat(g, n), max_iter=6)
        err = self._last_error.reshape(G, n)
        delta, conv = delta.reshape(G, n), conv.reshape(G, n)
        s = self.origin[oidx] + delta
        # distinct: each root's nearest other root farther than their accuracy (the
        # rule of :meth:`_close_pairs`, which decides the gains where one is not)
        D = np.abs(s[:, :, None] - s[:, None, :])
        D[:, np.arange(n), np.arange(n)] = np.inf
        j = np.argmin(D, axis=2) if n > 1 else np.zeros((G, n), int)
        dj = np.take_along_axis(D, j[:, :, None], axis=2)[:, :, 0] if n > 1 else \
            np.full((G, n), np.inf)
        close = dj <= 10.0 * (err + np.take_along_axis(err, j, axis=1)) + 8 * EPS * np.abs(s)
        ok = conv.all(axis=1)
        for k in np.flatnonzero(ok & close.any(axis=1)):
            ok[k] = self._close_pairs(s[k], err[k])[0].shape[0] == 0
        return delta, oidx, ok

    def _settle(self, guess, oidx, g: float, every_root: bool = True, newton_iter: int = 12,
                anchors=None, stall: bool = False, anchor_error=None):
        """Newton on every root from ``guess`` (``anchors``: see :meth:`newton`), then the
        Aberth iteration on the roots Newton did not settle or merged, the others held
        (see :meth:`aberth`), then (``every_root``) on all roots; (delta, certified) as
        :meth:`refine`. ``_anchors`` is left valid for the roots Newton settled."""
        new, conv = self.newton(guess, oidx, g, max_iter=newton_iter, anchors=anchors,
                                stall=stall, anchor_error=anchor_error)
        point, at, parts, valid = self._anchors
        err = self._last_error
        dup, seen = self._close_pairs(self.roots(new, oidx), err)
        if conv.all() and dup.shape[0] == 0:
            return new, True
        # re-solve the pairs seen from their larger index (the others certify only)
        dup = dup[seen] if seen.any() else dup
        done = conv.copy()
        done[dup.ravel()] = False
        guess = self._off_axis(guess, oidx, dup)
        start = np.where(done, new, guess)
        self._anchors = (point, at, parts, np.zeros_like(valid))
        if done.sum() < 0.5 * done.size:
            return self.refine(guess, oidx, g) if every_root else (new, False)
        new, ok = self.refine(start, oidx, g, done, err)
        if ok or not every_root:
            self._anchors = (point, at, parts, valid & done)    # held by the Aberth step
            return new, ok
        new, ok = self.refine(guess, oidx, g)                     # every root free
        # exactly real roots that did not converge: the Aberth iteration keeps a real
        # start real (the complex pair they may stand for is never formed): once more
        # with them off the axis, alternately up and down
        r = self.roots(new, oidx)
        stuck = np.flatnonzero((r.imag == 0) & ~(self._last_error <= 1e-8 * np.abs(r)))
        if ok or stuck.size == 0:
            return new, ok
        new[stuck] += 1e-3j * np.abs(r[stuck]) * (1 - 2 * (np.arange(stuck.size) % 2))
        return self.refine(new, oidx, g)

    def _off_axis(self, delta, oidx, pairs):
        """The starts ``delta`` with each merged pair ``pairs`` whose two starts are
        both exactly real pushed off the real axis (+-j h, h half their distance, at
        least 1e-6 |s|), so that the Aberth iteration can form a complex pair: in an
        arithmetic that keeps real roots exactly real (the secular function of a real
        plant is real on the real axis), two real starts never leave it."""
        if pairs.shape[0] == 0:
            return delta
        s = self.roots(delta, oidx)
        i, j = pairs[:, 0], pairs[:, 1]
        real = (s[i].imag == 0) & (s[j].imag == 0)
        if not real.any():
            return delta
        i, j = i[real], j[real]
        h = np.maximum(0.5 * np.abs(s[i] - s[j]), 1e-6 * np.abs(s[i]))
        out = np.array(delta, dtype=complex)
        out[i] += 1j * h
        out[j] -= 1j * h
        return out

    def branch_start(self, modes):
        """(delta, oidx) at g = 0 of the upper pole of each of ``modes`` (0-based), or None.

        The branch of mode k starts at its open-loop pole l_k+ (with a fixed
        controller part: the certified root about l_k+ of the loop at g = 0).
        """
        modes = np.asarray(modes, dtype=int)
        if not self.has_fixed:
            return np.zeros(modes.size, complex), modes.copy()
        out = self.start()
        if out is None:
            return None
        delta, oidx = out
        where = {int(o): i for i, o in enumerate(oidx)}
        if any(int(k) not in where for k in modes) or np.unique(oidx).size != oidx.size:
            return None
        pick = np.array([where[int(k)] for k in modes], dtype=int)
        return delta[pick].copy(), oidx[pick].copy()

    def follow(self, delta, oidx, g0: float, g1: float, max_halvings: int = 30):
        """Some branches (not all roots) continued from gain g0 to g1, or None.

        Newton on each root from the last one (O(modes) per root and step,
        vectorised over the roots); a step is halved when a root does not
        converge, when two of the followed roots meet, or when a root moves
        farther than a quarter of the distance from its origin to the nearest
        other open-loop pole (or of a fifth of its modulus, far from its
        origin), so that it does not jump to a neighbouring branch.
        Not a certificate of the whole spectrum: the callers check the full
        pole set once (:meth:`poles`) at the gain they report.
        """
        delta = np.array(delta, dtype=complex)
        oidx = np.asarray(oidx)
        if g1 == g0 or delta.size == 0:
            return delta
        sep = self._separation()[oidx]
        target, halvings = float(g1), 0
        g0, g1 = float(g0), float(g1)
        while g0 != g1:
            new, conv = self.newton(delta, oidx, target, max_iter=20)
            s_old, s_new = self.roots(delta, oidx), self.roots(new, oidx)
            ok = bool(conv.all() and self._distinct(s_new, self._last_error)
                      and np.all(np.abs(s_new - s_old) <= 0.25 * np.maximum(
                          sep, 0.2 * np.abs(s_old))))
            if ok:
                delta, g0 = new, target
                target, halvings = g1, max(halvings - 1, 0)
                continue
            halvings += 1
            if halvings > max_halvings:
                return None
            target = g0 + 0.5 * (target - g0)
        return delta

    def block_rows(self) -> int:
        """Roots per cache-sized block of a pass over the modes (:data:`_BLOCK_ENTRIES`)."""
        return _block_rows(self.m)

    def origin_tree(self):
        """The k-d tree of the origins (open-loop poles) in the plane, built once."""
        return self._origin_tree()

    def _separation(self) -> np.ndarray:
        """Per origin: the distance to the nearest other origin (open-loop pole)."""
        if getattr(self, "_sep", None) is None:
            tree = self._origin_tree()
            pts = np.column_stack([self.origin.real, self.origin.imag])
            d, _ = tree.query(pts, k=min(2, self.n))
            self._sep = d[:, -1] if d.ndim == 2 else np.full(self.n, np.inf)
        return self._sep

    @serialised
    def locus(self, gains, max_halvings: int = 40, start=None):
        """Tracked roots along ascending gains (continuation + Newton), or None.

        Each step predicts the roots by the secant of the last step (only
        over at most 4 times that step's length), takes as converged the roots
        whose Newton step from their last evaluated point (from the open loop: their
        origin) is certified the root at the new gain (f is affine in g at a fixed point,
        :meth:`affine`; :mod:`._secular_bounds`), runs Newton (6 steps) on every other root
        and the Aberth iteration on the roots Newton did not settle or merged,
        the settled ones held (:meth:`_settle`; all roots free only when that
        fails), and accepts the set by the certificate of :meth:`refine`.

        Parameters
        ----------
        gains : array_like
            Ascending gains >= 0 (the first is where the tracking starts;
            g = 0 starts from the open-loop poles).
        max_halvings : int
            How often a gain step may be halved when the iteration fails or
            two roots merge (a jump to another branch).
        start : (delta, oidx), optional
            The roots at ``gains[0]`` when already known.

        Returns
        -------
        list of (delta, oidx) or None
            One per gain, every root on its branch (same order throughout); summed in
            complex arithmetic also at real points (:func:`._secular_real.complex_sums`).
        """
        with complex_sums(self):
            return self._continue(gains, max_halvings, start)

    def _continue(self, gains, max_halvings: int, start):
        """:meth:`locus` in the arithmetic it chose."""
        gains = np.asarray(gains, dtype=float)
        first = start if start is not None else self.start() if gains[0] == 0.0 else \
            self.poles(gains[0])
        if first is None:
            return None
        delta, oidx = first
        out = [(delta, oidx)]
        g0, slope, h_prev = float(gains[0]), None, 0.0
        from ._secular_bounds import start_anchors  # f at the last evaluated points
        anchors = start_anchors(self, delta, oidx)
        for g1 in gains[1:]:
            g1 = float(g1)
            target, halvings = g1, 0
            while g0 < g1:
                h = target - g0
                # the secant predictor over at most 4 x the step it was measured on (a
                # tiny step, e.g. onto a crossing gain next to a grid gain, measures the
                # roots' rounding noise, which a long extrapolation amplifies)
                guess = delta if slope is None or h > 4.0 * h_prev else delta + slope * h
                # Newton first (no O(n) repulsion sum per root), Aberth on the roots it
                # did not settle or merged (the others held), on all of them last
                new, ok = self._settle(guess, oidx, target, anchors=anchors, newton_iter=6)
                if ok:
                    anchors = self._anchors
                    slope, h_prev = (new - delta) / h, h
                    delta, g0 = new, target
                    target, halvings = g1, max(halvings - 1, 0)
                    continue
                halvings += 1
                if halvings > max_halvings:
                    return None
                slope = None if halvings > 2 else slope
                target = g0 + 0.5 * h
            out.append((delta, oidx))
        return out
