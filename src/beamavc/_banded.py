"""Complex-symmetric banded solves, vectorised across frequencies (package-internal).

The dynamic stiffness ``Z(omega) = K + j omega C - omega^2 M`` of a banded
model is complex symmetric with the band of K, C and M. Its LDL^T
factorisation without pivoting costs O(N b^2) per frequency; here the row
recursion runs once, with every arithmetic step a numpy operation across all
the frequencies of a chunk, so nothing of size N x N (nor N x F beyond one
block of rows) is ever formed, and the Python overhead is paid per row, not
per row and frequency.

No pivoting is safe when 0 lies outside the numerical range of Z: then a
complex rotation of Z has a definite Hermitian part and the elimination has
bounded growth (Golub & Van Loan, Matrix Computations, 4th ed., sec. 4.4 /
Higham, Accuracy and Stability, sec. 10.4). For ``omega > 0`` this holds when
C is positive semi-definite with ``x^T C x = 0 => x^T M x = 0`` impossible...
i.e. whenever ``Im x^H Z x = omega x^H C x > 0`` for every x != 0 (C positive
definite) or, for Rayleigh damping ``C = alpha M + beta K`` with alpha > 0 or
beta > 0 (then x^H Z x = 0 needs x^H K x = omega^2 x^H M x and
x^H C x = 0 together, impossible). The growth is then ~ 1 / (2 zeta) near a
resonance. :func:`pivot_free_safe` states that test; callers send the other
frequencies (omega = 0, undamped models) to a pivoted banded LU.
"""

from __future__ import annotations

import functools

import numpy as np

from ._arrays import is_sparse

__all__ = ["band_width", "lower_band", "pivot_free_safe", "shifted_band_solve"]

#: bytes of working storage per chunk of frequencies (stored factors + one block of rows)
CHUNK_BYTES = 1 << 28
#: rows of Z formed at once (vectorised) inside the row recursion
ROW_BLOCK = 16


def band_width(a) -> int:
    """Largest |i - j| over the non-zero entries of a (sparse or dense) matrix."""
    if is_sparse(a):
        c = a.tocoo()
        return int(np.abs(c.row - c.col).max()) if c.nnz else 0
    i, j = np.nonzero(np.asarray(a))
    return int(np.abs(i - j).max()) if i.size else 0


def lower_band(a, b: int) -> np.ndarray:
    """Lower band storage ``ab[k, i] = a[i, i - k]`` (k = 0..b, zero for i < k), float."""
    n = a.shape[0]
    ab = np.zeros((b + 1, n))
    if is_sparse(a):
        c = a.tocoo()
        c.sum_duplicates()
        keep = (c.row >= c.col) & (c.row - c.col <= b)
        ab[c.row[keep] - c.col[keep], c.row[keep]] = c.data[keep]
    else:
        a = np.asarray(a, dtype=float)
        for k in range(b + 1):
            ab[k, k:] = np.diagonal(a, -k)
    return ab


def upper_band(a, b: int) -> np.ndarray:
    """``ab[k, i] = a[i - k, i]`` (the transpose's lower band), to test symmetry."""
    return lower_band(a.T, b)


def pivot_free_safe(omega: np.ndarray, rayleigh, damping_definite: bool) -> np.ndarray:
    """Which frequencies the unpivoted LDL^T may take (see the module docstring).

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s].
    rayleigh : tuple (alpha, beta) or None
        Rayleigh coefficients of C, when C = alpha M + beta K.
    damping_definite : bool
        Whether C is known to be positive definite.
    """
    w = np.asarray(omega, dtype=float)
    ok = damping_definite or (rayleigh is not None
                              and (rayleigh[0] > 0.0 or rayleigh[1] > 0.0)
                              and rayleigh[0] >= 0.0 and rayleigh[1] >= 0.0)
    return (w > 0.0) & bool(ok)


def shifted_band_solve(Kl: np.ndarray, Cl: np.ndarray, Ml: np.ndarray, omega: np.ndarray,
                       in_rows: np.ndarray, B: np.ndarray, out_rows: np.ndarray,
                       S: np.ndarray, rayleigh=None, exact: bool = False,
                       chunk_bytes: int = CHUNK_BYTES) -> np.ndarray:
    """``S Z(omega)^-1 B`` for complex-symmetric banded Z, all frequencies at once.

    Parameters
    ----------
    Kl, Cl, Ml : ndarray, shape (b + 1, N)
        Lower band storage (:func:`lower_band`) of K [N/m], C [N s/m], M [kg].
    omega : ndarray, shape (F,)
        Angular frequencies [rad/s] (all safe for the unpivoted elimination).
    in_rows : ndarray of int, shape (q,)
        Rows where the load B is non-zero (0-based, increasing).
    B : ndarray, shape (q, m)
        Those rows of the load matrix.
    out_rows : ndarray of int, shape (r,)
        Rows the output S reads (0-based, increasing).
    S : ndarray, shape (p, r)
        Those columns of the output matrix.
    rayleigh : tuple (alpha, beta), optional
        When C = alpha M + beta K: the solve works on ``K - mu M`` with
        ``Z = (1 + j omega beta) (K - mu M)`` (fewer operations per row).
    exact : bool
        K holds an exactly representable (integer) pattern whose unpivoted
        LDL^T is exact in floating point; with ``rayleigh`` and b = 2 the
        recursion then carries the deviations of the factors from that exact
        factorisation (see :func:`_rows_b2_split`), so the O(omega^2)
        dynamic part is not lost to cond(K) ~ N^4.
    chunk_bytes : int
        Working-storage budget per chunk of frequencies [bytes].

    Returns
    -------
    ndarray, shape (F, p, m), complex
    """
    w = np.asarray(omega, dtype=float)
    b, n = Kl.shape[0] - 1, Kl.shape[1]
    m = B.shape[1]
    r0 = int(out_rows.min())
    stored = n - r0                                  # rows kept for the back substitution
    per_freq = 16 * (stored * (b + 2 + m) + ROW_BLOCK * (b + 1)) + 1
    fc = int(max(1, min(w.size, chunk_bytes // per_freq)))
    out = np.empty((w.size, S.shape[0], m), dtype=complex)
    for f0 in range(0, w.size, fc):
        out[f0:f0 + fc] = _solve_chunk(Kl, Cl, Ml, w[f0:f0 + fc], in_rows, B, out_rows, S, b,
                                       n, m, r0, rayleigh, exact)
    return out


def _z_block(Kl, Cl, Ml, i0, i1, shift, scale_c, mask):
    """Z[i, i - k] for rows i0..i1-1 as (rows, b + 1, F): K - shift M (+ scale_c C)."""
    Zb = np.empty((i1 - i0, Kl.shape[0], shift.size), dtype=complex)
    Zb[:] = Kl[:, i0:i1].T[:, :, None]
    m_bands, c_bands = mask
    for k in m_bands:
        Zb[:, k] -= Ml[k, i0:i1, None] * shift
    for k in c_bands:
        Zb[:, k] += Cl[k, i0:i1, None] * scale_c
    return Zb


def _solve_chunk(Kl, Cl, Ml, w, in_rows, B, out_rows, S, b, n, m, r0, rayleigh, exact):
    F = w.size
    if rayleigh is not None:
        # Z = (1 + j w beta) (K - mu M), mu = (w^2 - j w alpha) / (1 + j w beta)
        alpha, beta = rayleigh
        factor = 1.0 + 1j * w * beta
        shift, scale_c = (w * w - 1j * w * alpha) / factor, None
        mask = ([k for k in range(b + 1) if Ml[k].any()], [])
    else:
        factor, shift, scale_c = None, (w * w).astype(complex), 1j * w
        mask = ([k for k in range(b + 1) if Ml[k].any()],
                [k for k in range(b + 1) if Cl[k].any()])
    q0 = int(in_rows.min())
    rhs = {int(r): np.ascontiguousarray(np.broadcast_to(B[i][:, None], (m, F)), dtype=complex)
           for i, r in enumerate(in_rows)}
    stored = n - r0
    Ls = np.empty((stored, b, F), dtype=complex)       # L[i, i-k], k = 1..b
    Ws = np.empty((stored, m, F), dtype=complex)       # D^-1 L^-1 B, row i
    split = exact and rayleigh is not None and b == 2 and not Ml[2].any()
    run = _rows_b2_split if split else _rows_b2 if b == 2 else _rows_general
    run(Kl, Cl, Ml, shift, scale_c, mask, q0, r0, rhs, Ls, Ws, b, n, m, F)
    # back substitution y_i = w_i - sum_k L[i+k, i] y_{i+k}, rows n-1 .. r0
    Y = Ws                                             # in place
    for i in range(n - 1, r0 - 1, -1):
        yi = Y[i - r0]
        for k in range(1, min(b, n - 1 - i) + 1):
            yi -= Ls[i + k - r0, k - 1] * Y[i + k - r0]
    Yr = Y[out_rows - r0]                              # (r, m, F)
    out = np.einsum("pr,rmf->fpm", S, Yr)
    if factor is not None:
        out /= factor[:, None, None]
    return out


def _rows_b2(Kl, Cl, Ml, shift, scale_c, mask, q0, r0, rhs, Ls, Ws, b, n, m, F):
    """The row recursion for bandwidth 2 (lumped beams), written out."""
    cz = np.zeros(F, dtype=complex)
    a1 = cz.copy()                      # L[i-1, i-2]
    r1, r2 = cz.copy(), cz.copy()       # 1 / D[i-1], 1 / D[i-2]
    z1, z2 = np.zeros((m, F), complex), np.zeros((m, F), complex)   # z[i-1], z[i-2]
    l1, l2, g1, t = cz.copy(), cz.copy(), cz.copy(), cz.copy()
    d = cz.copy()
    zt = np.zeros((m, F), complex)
    for i0 in range(0, n, ROW_BLOCK):
        i1 = min(n, i0 + ROW_BLOCK)
        Zb = _z_block(Kl, Cl, Ml, i0, i1, shift, scale_c, mask)
        for i in range(i0, i1):
            z0_, z1_, z2_ = Zb[i - i0]
            np.multiply(z2_, r2, out=l2)                 # L[i, i-2]
            np.multiply(z2_, a1, out=t)
            np.subtract(z1_, t, out=g1)                  # L[i, i-1] D[i-1]
            np.multiply(g1, r1, out=l1)
            np.multiply(g1, l1, out=t)
            np.subtract(z0_, t, out=d)
            np.multiply(z2_, l2, out=t)
            d -= t                                       # D[i]
            r2, r1 = r1, r2
            np.divide(1.0, d, out=r1)
            if i >= q0:
                zi = rhs[i].copy() if i in rhs else np.zeros((m, F), complex)
                np.multiply(l1, z1, out=zt)
                zi -= zt
                np.multiply(l2, z2, out=zt)
                zi -= zt
                z2, z1 = z1, zi
            if i >= r0:
                Ls[i - r0, 0] = l1
                Ls[i - r0, 1] = l2
                np.multiply(z1, r1, out=Ws[i - r0])
            a1, l1 = l1, a1


def _rows_general(Kl, Cl, Ml, shift, scale_c, mask, q0, r0, rhs, Ls, Ws, b, n, m, F):
    """The row recursion for any bandwidth b."""
    # window of the last b rows (index t = 1..b -> row i - t)
    Lw = [np.zeros((b, F), dtype=complex) for _ in range(b + 1)]
    Rw = [np.zeros(F, dtype=complex) for _ in range(b + 1)]    # 1 / D
    Zw = [np.zeros((m, F), dtype=complex) for _ in range(b + 1)]   # L^-1 B
    g = np.empty((b + 1, F), dtype=complex)
    for i0 in range(0, n, ROW_BLOCK):
        i1 = min(n, i0 + ROW_BLOCK)
        Zb = _z_block(Kl, Cl, Ml, i0, i1, shift, scale_c, mask)
        for i in range(i0, i1):
            zi = Zb[i - i0]
            Lw.insert(0, Lw.pop())                   # recycle the oldest row's buffers
            Rw.insert(0, Rw.pop())
            Zw.insert(0, Zw.pop())
            Li, ri, zr = Lw[0], Rw[0], Zw[0]
            kmax = min(b, i)
            # g_k = Z[i, i-k] - sum_{t > k} g_t L[i-k, i-t]   (g_k = L[i, i-k] D[i-k])
            d = zi[0].copy()
            for k in range(kmax, 0, -1):
                gk = g[k]
                gk[:] = zi[k]
                for t in range(k + 1, kmax + 1):
                    gk -= g[t] * Lw[k][t - k - 1]
                np.multiply(gk, Rw[k], out=Li[k - 1])
                d -= gk * Li[k - 1]
            if kmax < b:
                Li[kmax:] = 0.0
            np.divide(1.0, d, out=ri)
            # forward substitution z_i = B_i - sum_k L[i, i-k] z_{i-k}
            if i < q0:
                zr[:] = 0.0
            else:
                if i in rhs:
                    zr[:] = rhs[i]
                else:
                    zr[:] = 0.0
                for k in range(1, kmax + 1):
                    zr -= Li[k - 1] * Zw[k]
            if i >= r0:
                Ls[i - r0] = Li
                np.multiply(zr, ri, out=Ws[i - r0])


def _exact_factors_b2(Kl):
    """Unpivoted LDL^T of the real band-2 pattern (per row: g1, l1, l2, D, 1/D)."""
    n = Kl.shape[1]
    g1 = np.zeros(n)
    l1 = np.zeros(n)
    l2 = np.zeros(n)
    D = np.zeros(n)
    a1 = r1 = r2 = 0.0
    p0, p1, p2 = (Kl[k].tolist() for k in range(3))
    for i in range(n):
        li2 = p2[i] * r2
        gi = p1[i] - p2[i] * a1
        li1 = gi * r1
        d = p0[i] - gi * li1 - p2[i] * li2
        g1[i], l1[i], l2[i], D[i] = gi, li1, li2, d
        r2, r1 = r1, 1.0 / d
        a1 = li1
    return g1, l1, l2, D, 1.0 / D


def exact_integer_order(pattern):
    """True (reversed), False (natural) or None: the row order whose LDL^T is exact.

    For an integer band-2 pattern, the unpivoted LDL^T is exact in floating
    point when all its factors are integers (the lumped beam's D^T D taken
    from the free end: D_i = 1, L = the curvature stencil).
    """
    for rev in (True, False):
        a = reverse_rows_cols(pattern) if rev else pattern
        Kl = lower_band(a, 2)
        if not np.array_equal(Kl, np.round(Kl)):
            return None
        g1, l1, l2, D, _ = _exact_factors_b2(Kl)
        if all(np.array_equal(x, np.round(x)) for x in (g1, l1, l2, D)) and np.all(D != 0):
            return rev
    return None


def reverse_rows_cols(a):
    """``P a P`` with P the reversal permutation (sparse stays sparse)."""
    if is_sparse(a):
        c = a.tocoo()
        n = a.shape[0]
        return type(c)((c.data, (n - 1 - c.row, n - 1 - c.col)), shape=a.shape)
    return np.asarray(a)[::-1, ::-1]


def _exact_forward(L1, L2, rhs, q0, n, m):
    """z0 = L0^-1 B for the exact band-2 factor (real, (n, m)), by rows."""
    Z0 = np.zeros((n, m))
    first = {i: v[:, 0].real.tolist() for i, v in rhs.items()}
    l1, l2 = L1.tolist(), L2.tolist()
    prev1, prev2 = [0.0] * m, [0.0] * m
    for i in range(q0, n):
        f = first.get(i)
        cur = [(f[j] if f is not None else 0.0) - l1[i] * prev1[j] - l2[i] * prev2[j]
               for j in range(m)]
        Z0[i] = cur
        prev2, prev1 = prev1, cur
    return Z0


def _rows_b2_split(Kl, Cl, Ml, shift, scale_c, mask, q0, r0, rhs, Ls, Ws, b, n, m, F):
    """Band-2 recursion on Z = P - shift M carried as deviations from the LDL^T of P.

    P (the integer stiffness pattern) factors exactly: P = L0 D0 L0^T. Every
    factor of Z is written as its exact part plus a deviation (g1 = g1_0 +
    dg1, l = l_0 + dl, D = D_0 + dD, 1/D = r_0 + dr) and only the deviations,
    which are O(shift), are computed: no difference of two O(1) numbers is
    ever formed, so the dynamic part keeps full relative precision instead of
    eps cond(P). M is tridiagonal (e2 = 0).
    """
    G1, L1, L2, D0, R0 = _exact_factors_b2(Kl)
    p2 = Kl[2]
    cz = np.zeros(F, dtype=complex)
    da1 = cz.copy()                     # deviation of L[i-1, i-2]
    dr1, dr2 = cz.copy(), cz.copy()     # deviations of 1 / D[i-1], 1 / D[i-2]
    dz1, dz2, dzn = (np.zeros((m, F), complex) for _ in range(3))
    Z0 = _exact_forward(L1, L2, rhs, q0, n, m)
    dg1, dl1, dl2, t, u, dD, l1, l2, r = (cz.copy() for _ in range(9))
    zt = np.zeros((m, F), complex)
    for i0 in range(0, n, ROW_BLOCK):
        i1 = min(n, i0 + ROW_BLOCK)
        Eb = np.empty((i1 - i0, 2, F), dtype=complex)     # e0, e1 = -shift M
        Eb[:, 0] = Ml[0, i0:i1, None] * shift
        Eb[:, 1] = Ml[1, i0:i1, None] * shift
        np.negative(Eb, out=Eb)
        for i in range(i0, i1):
            e0, e1 = Eb[i - i0]
            pi2, g10, l10, l20 = p2[i], G1[i], L1[i], L2[i]
            # dg1 = e1 - p2 da1
            np.multiply(da1, pi2, out=t)
            np.subtract(e1, t, out=dg1)
            # dl1 = dg1 (r1_0 + dr1) + g1_0 dr1 ; r1_0 = R0[i-1]
            r10 = R0[i - 1] if i >= 1 else 0.0
            np.add(dr1, r10, out=u)
            np.multiply(dg1, u, out=dl1)
            np.multiply(dr1, g10, out=t)
            dl1 += t
            # dl2 = p2 dr2
            np.multiply(dr2, pi2, out=dl2)
            np.add(dl1, l10, out=l1)
            np.add(dl2, l20, out=l2)
            # dD = e0 - dg1 l1 - g1_0 dl1 - p2 dl2
            np.multiply(dg1, l1, out=t)
            np.subtract(e0, t, out=dD)
            np.multiply(dl1, g10, out=t)
            dD -= t
            np.multiply(dl2, pi2, out=t)
            dD -= t
            # 1/D = r0 + dr, dr = -dD r0 / (D0 + dD)
            np.add(dD, D0[i], out=u)
            np.divide(-R0[i], u, out=r)
            dr2, dr1 = dr1, dr2
            np.multiply(dD, r, out=dr1)
            if i >= q0:
                # z = z0 + dz, z0 = L0^-1 B exact (real, frequency-free):
                # dz_i = -(dl1 z0_{i-1} + l1 dz_{i-1} + dl2 z0_{i-2} + l2 dz_{i-2})
                np.multiply(l1[None], dz1, out=dzn)
                np.multiply(l2[None], dz2, out=zt)
                dzn += zt
                if i >= 1:
                    np.multiply(dl1[None], Z0[i - 1][:, None], out=zt)
                    dzn += zt
                if i >= 2:
                    np.multiply(dl2[None], Z0[i - 2][:, None], out=zt)
                    dzn += zt
                np.negative(dzn, out=dzn)
                dz2, dz1, dzn = dz1, dzn, dz2
            if i >= r0:
                Ls[i - r0, 0] = l1
                Ls[i - r0, 1] = l2
                # w = z / D = (z0 + dz)(r0 + dr) = z0 r0 + z0 dr + dz (r0 + dr)
                np.add(dr1, R0[i], out=u)
                wi = Ws[i - r0]
                np.multiply(dz1, u[None], out=wi)
                wi += Z0[i][:, None] * dr1[None]
                wi += Z0[i][:, None] * R0[i]
            da1, dl1 = dl1, da1


# ------------------------------------------------------------------ uniform chain
#: smallest lumped beam the chain solve takes: below it the banded LDL^T (eps N^2
#: amplification) is as accurate and fast enough
CHAIN_MIN_DOF = 1000
#: largest kappa L (evanescent wavenumber x length) the chain solve takes, the range
#: it is tested over (the paper's beam: ~1.2 MHz; mode 32 has kappa L ~ 99; the
#: powers overflow near kappa L ~ 700)
CHAIN_KAPPA_L = 500.0


@functools.lru_cache(maxsize=128)
def _unipotent_power(k: int) -> np.ndarray:
    """``J^k`` for J the 4 x 4 upper triangular matrix of ones (exact integers).

    ``(J^k)_{i, i+d} = C(k + d - 1, d)``: J is one step of the cumulative
    differences (y, del y, del^2 y, del^3 y) with del^3 y held.
    """
    out = np.array(_unipotent_power_int(k), dtype=float)
    out.flags.writeable = False
    return out


class _Powers:
    """``T^(2^j) = J^(2^j) + E_j`` for the interior step ``T = J + 1 eps^T`` (all frequencies).

    The exact part J^k (integers) is never added to the deviation E_k: products
    are formed as ``J^m E_n + E_m J^n + E_m E_n`` so the O(omega^2) dynamic part
    keeps full relative precision however large J^k is (the static chain has no
    rounding at all).
    """

    def __init__(self, eps: np.ndarray, kmax: int):
        ones = np.ones(4)
        self.J = [_unipotent_power(1)]
        self.E = [ones[None, :, None] * eps[:, None, :]]          # (F, 4, 4): 1 eps^T
        j = 1
        while (1 << j) <= kmax:
            Jp, Ep = self.J[-1], self.E[-1]
            self.J.append(_unipotent_power(1 << j))
            self.E.append(np.matmul(Jp, Ep) + np.matmul(Ep, Jp) + np.matmul(Ep, Ep))
            j += 1

    def apply(self, k: int, vs: np.ndarray, dv: np.ndarray):
        """``T^k (vs + dv)`` as (exact static part, deviation): vs (4,), dv (F, 4)."""
        j = 0
        while k:
            if k & 1:
                Jj, Ej = self.J[j], self.E[j]
                dv = dv @ Jj.T + np.einsum("fij,fj->fi", Ej, vs[None, :] + dv)
                vs = Jj @ vs
            k >>= 1
            j += 1
        return vs, dv


_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def _unipotent_power_int(k: int) -> list:
    """``J^k`` as Python integers (exact minors for :func:`_wedge_matrix`)."""
    from math import comb

    return [[(comb(k + j - i - 1, j - i) if k > 0 else 0) if j > i else int(j == i)
             for j in range(4)] for i in range(4)]


@functools.lru_cache(maxsize=128)
def _wedge_matrix(k: int) -> np.ndarray:
    """Second compound (all 2 x 2 minors) of J^k, exactly (integer minors)."""
    m = _unipotent_power_int(k)
    out = np.array([[float(m[i][k_] * m[j][l] - m[i][l] * m[j][k_]) for (k_, l) in _PAIRS]
                    for (i, j) in _PAIRS])
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=1)
def _compound_step() -> np.ndarray:
    """C[k, ij, kl]: the compound of ``J + 1 eps^T`` minus that of J is ``eps_k C[k]``."""
    J1 = _unipotent_power_int(1)
    C = np.zeros((4, 6, 6))
    for a, (i, j) in enumerate(_PAIRS):
        for b, (k, l) in enumerate(_PAIRS):
            C[l, a, b] += J1[i][k] - J1[j][k]
            C[k, a, b] += J1[j][l] - J1[i][l]
    C.flags.writeable = False
    return C


def _wedge(x, y):
    """``x ^ y`` (components over :data:`_PAIRS`) of 4-vectors (..., 4)."""
    return np.stack([x[..., k] * y[..., l] - x[..., l] * y[..., k] for (k, l) in _PAIRS],
                    axis=-1)


class _CompoundPowers(_Powers):
    """Powers of the second compound of T (acts on 2-planes of solutions), split as in
    :class:`_Powers`. A pair of clamp solutions grows like e^(kappa x) each, but their
    2 x 2 minors only like e^(kappa x): the free-end determinant read from the compound
    has no e^(kappa L) cancellation. The compound of ``J + 1 eps^T`` is linear in eps:
    ``[ij, kl] = ^2 J + eps_l (J_ik - J_jk) + eps_k (J_jl - J_il)``.
    """

    def __init__(self, eps: np.ndarray, kmax: int):
        self.J = [_wedge_matrix(1)]
        self.E = [np.einsum("fk,kab->fab", eps, _compound_step())]
        j = 1
        while (1 << j) <= kmax:
            Jp, Ep = self.J[-1], self.E[-1]
            self.J.append(_wedge_matrix(1 << j))
            self.E.append(np.matmul(Jp, Ep) + np.matmul(Ep, Jp) + np.matmul(Ep, Ep))
            j += 1


def lumped_chain_solve(scale: float, dm: float, a: float, omega: np.ndarray, rayleigh,
                       n: int, in_rows: np.ndarray, B: np.ndarray, out_rows: np.ndarray,
                       S: np.ndarray) -> np.ndarray:
    """``S Z(omega)^-1 B`` of the uniform lumped beam, O(log N) per frequency.

    The lumped cantilever (:class:`beamavc.LumpedBeam`) has
    ``K = scale D^T D`` (D the curvature operator), M tridiagonal with ``a``
    off the diagonal, ``dm - 2 a`` on it and ``dm / 2 - a`` at the free end,
    and C = alpha M + beta K. Every row away from the free end is the same
    recurrence: in the backward differences ``X_n = (y, del y, del^2 y,
    del^3 y)_n`` it is the step ``X_{c+2} = T X_{c+1} + 1 f_c / scale`` with
    ``T = J + 1 eps^T``, J exact (ones on and above the diagonal),
    ``eps = (mu / scale) (dm, -dm, a, 0)`` and
    ``mu = (omega^2 - j omega alpha) / (1 + j omega beta)``. The clamp fixes
    X_2 up to the curvature del^2 y_2 and its difference del^3 y_2; the two
    free-end rows (shear and moment) fix them. T^k comes from repeated
    squaring with the exact part J^k kept apart from the O(mu) deviation, so
    neither the N^4 condition of K (the static chain is integer arithmetic)
    nor the length of the chain costs accuracy. Every quantity that would
    cancel is read as a 2 x 2 minor from the second compound of T
    (:class:`_CompoundPowers`): the free-end determinant, and for a force on
    an interior row the minor of the clamp solution vanishing at the sensor
    with the force's particular solution; by symmetry the force is put on the
    row farther from the clamp. What is left is ~ eps times the physical
    sensitivity (the resonance amplification): measured <= 9e-15 for H_{N,1}
    and interior pairs from 1 Hz to 1.2 MHz (kappa L = 500) at N = 1000..100,000,
    against a 260-digit transfer-matrix solve (``tests/reference_frf.py``).

    Parameters
    ----------
    scale : float
        K_delta / dL^2 [N/m].
    dm, a : float
        Element mass [kg] and the off-diagonal entry of M [kg] (dm / 4 - dJ / dL^2,
        given separately so that the translational mass dm is not a difference).
    omega : ndarray, shape (F,)
        Angular frequencies [rad/s], >= 0.
    rayleigh : tuple (alpha, beta)
        Rayleigh coefficients [1/s], [s].
    n : int
        Number of nodes N (>= 4).
    in_rows, B, out_rows, S
        As :func:`shifted_band_solve` (0-based rows, any order).

    Returns
    -------
    ndarray, shape (F, p, m), complex
    """
    w = np.asarray(omega, dtype=float)
    alpha, beta = rayleigh
    factor = 1.0 + 1j * w * beta
    mu = (w * w - 1j * w * alpha) / factor
    F = w.size
    r = mu / scale
    zf = np.zeros(F)
    eps = np.stack([r * dm, -r * dm, r * a, zf], axis=1)                  # (F, 4)
    pw = _Powers(eps, n)
    ones = np.ones(4)
    zero = np.zeros((F, 4), dtype=complex)
    v2, v3 = np.array([3.0, 2.0, 1.0, 0.0]), np.array([-2.0, -1.0, 0.0, 1.0])
    # free-end rows / scale on X_N, static (integer) + dynamic parts: the shear
    # (row N-1 + row N) and the moment (row N); this pair keeps the 2 x 2 static
    # system [[0, -1], [1, N - 2]] free of cancellation (det = 1)
    R1s, R2s = np.array([0.0, 0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0, 0.0])
    R1d = np.stack([-1.5 * r * dm, r * (dm + a), -r * a, zf], axis=1)
    R2d = np.stack([-0.5 * r * dm, r * a, zf, zf], axis=1)

    def rows(vs, dv):                   # (R1 X, R2 X) for X = vs + dv
        x = vs[None, :] + dv
        return (R1s @ vs + dv @ R1s + np.einsum("fi,fi->f", R1d, x),
                R2s @ vs + dv @ R2s + np.einsum("fi,fi->f", R2d, x))

    # the free-end determinant det [R1; R2] T^(N-2) [v2, v3] from the compound
    cp = _CompoundPowers(eps, n)
    RRs = _wedge(R1s, R2s)
    RRd = _wedge(R1s[None] + R1d, R2s[None] + R2d) - RRs[None]

    def wedge_rows(vs, dv):             # <R1 ^ R2, X> for a 2-plane X = vs + dv
        return RRs @ vs + dv @ RRs + np.einsum("fi,fi->f", RRd, vs[None, :] + dv)

    det = wedge_rows(*cp.apply(n - 2, _wedge(v2, v3), np.zeros((F, 6), dtype=complex)))
    shape = {}

    def vanishing_at(lo):
        """(row b, state X_b) of the clamp solution with y_lo = 0."""
        if lo not in shape:
            if lo == 0:                 # y_1 = del^2 y_2 - del^3 y_2: X_2 = 1
                shape[lo] = (1, ones.copy(), zero)
            elif lo == 1:               # y_2 = 3 del^2 y_2 - 2 del^3 y_2
                shape[lo] = (1, np.array([0.0, 1.0, 2.0, 3.0]), zero)
            else:
                # X_lo = y(v2) U(v3) - y(v3) U(v2): component i is the minor (0, i) of
                # the clamp 2-plane at row lo, read from the compound (no cancellation)
                ws, wd = cp.apply(lo - 1, _wedge(v2, v3), np.zeros((F, 6), dtype=complex))
                shape[lo] = (lo, np.concatenate([[0.0], ws[:3]]),
                             np.concatenate([np.zeros((F, 1), complex), wd[:, :3]], axis=1))
        return shape[lo]

    def receptance(lo, hi):             # y_lo for a unit force on row hi >= lo
        b, zs, dz = vanishing_at(lo)
        if hi <= n - 3:
            # -(R1 P)(R2 Q) + (R2 P)(R1 Q), P = T^(N-3-hi) 1, Q = T^(N-1-b) X_b: a minor,
            # propagated as the 2-plane 1 ^ T^(hi+2-b) X_b from row hi to the free end
            us, du = pw.apply(hi + 2 - b, zs, dz)
            num = -wedge_rows(*cp.apply(n - 3 - hi, _wedge(ones, us),
                                        _wedge(ones[None], du)))
        else:
            t1, t2 = rows(*pw.apply(n - 1 - b, zs, dz))
            num = t2 if hi == n - 2 else t2 - t1
        return num / (scale * det)

    # nodal receptances G[r, q]; by symmetry each is evaluated with the force on the
    # row farther from the clamp, where the response is the clamp solution alone (a
    # force near the clamp read at the tip would cancel ~N^2 between the particular
    # and the homogeneous solution)
    in_rows = [int(i) for i in in_rows]
    out_rows = [int(i) for i in out_rows]
    G = np.empty((F, len(out_rows), len(in_rows)), dtype=complex)
    for jr, ro in enumerate(out_rows):
        for iq, q in enumerate(in_rows):
            G[:, jr, iq] = receptance(min(ro, q), max(ro, q))
    out = np.einsum("pr,frq,qm->fpm", S, G, B)
    return out / factor[:, None, None]


def _chain_determinant(scale: float, dm: float, a: float, omega: np.ndarray,
                       n: int) -> np.ndarray:
    """The free-end determinant of the undamped chain (real, polynomial in omega^2).

    Up to a constant factor it is ``det(K - omega^2 M) / scale^N``: the step of the
    recurrence divides by the constant coefficient of del^4 y only, so it has no
    poles and its zeros are the natural frequencies, each simple. Read from the
    second compound (:class:`_CompoundPowers`), so without e^(kappa L) cancellation.
    """
    w = np.asarray(omega, dtype=float)
    r = (w * w) / scale
    zf = np.zeros(w.size)
    eps = np.stack([r * dm, -r * dm, r * a, zf], axis=1).astype(complex)
    R1s, R2s = np.array([0.0, 0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0, 0.0])
    R1d = np.stack([-1.5 * r * dm, r * (dm + a), -r * a, zf], axis=1)
    R2d = np.stack([-0.5 * r * dm, r * a, zf, zf], axis=1)
    RRs = _wedge(R1s, R2s)
    RRd = _wedge(R1s[None] + R1d, R2s[None] + R2d) - RRs[None]
    v23 = _wedge(np.array([3.0, 2.0, 1.0, 0.0]), np.array([-2.0, -1.0, 0.0, 1.0]))
    vs, dv = _CompoundPowers(eps, n).apply(n - 2, v23, np.zeros((w.size, 6), complex))
    return (RRs @ vs + dv @ RRs + np.einsum("fi,fi->f", RRd, vs[None, :] + dv)).real


def chain_omega_max(scale: float, dm: float, n: int) -> float:
    """Highest frequency [rad/s] the chain solve takes: kappa L <= :data:`CHAIN_KAPPA_L`.

    kappa is the Euler-Bernoulli evanescent wavenumber, ``kappa dL = (omega^2 dm /
    scale)^(1/4)`` (rotary inertia only lowers it).
    """
    return (CHAIN_KAPPA_L / n) ** 2 * float(np.sqrt(scale / dm))


def lumped_chain_natural_frequencies(scale: float, dm: float, a: float, n: int,
                                     omega_max: float) -> np.ndarray:
    """The natural frequencies up to ``omega_max`` of the uniform lumped beam [rad/s].

    Zeros of :func:`_chain_determinant`, bracketed on a grid of 40 points per
    mode spacing (in the mode index x of the Euler-Bernoulli estimate
    ``omega ~ (x pi / N)^2 sqrt(scale / dm)``, x ~ k - 1/2) and refined by
    bisection to the last bit. For ``omega_max`` up to :func:`chain_omega_max`
    (the low, well separated modes).
    """
    unit = (np.pi / n) ** 2 * np.sqrt(scale / dm)
    x = np.arange(0.3, np.sqrt(omega_max / unit) + 0.025, 0.025)
    grid = np.concatenate([[0.0], np.minimum(unit * x * x, omega_max)])
    d = _chain_determinant(scale, dm, a, grid, n)
    idx = np.flatnonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)
    lo, hi = grid[idx], grid[idx + 1]
    dlo = d[idx]
    for _ in range(80):
        if np.all(hi - lo <= 4 * np.finfo(float).eps * hi):
            break
        mid = 0.5 * (lo + hi)
        dmid = _chain_determinant(scale, dm, a, mid, n)
        left = np.sign(dmid) == np.sign(dlo)
        lo = np.where(left, mid, lo)
        dlo = np.where(left, dmid, dlo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)
