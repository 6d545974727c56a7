"""Independent references for the direct FRF of the lumped beam at large N.

Nothing here calls beamavc's solvers; the lumped model (eq. 2-13) is rebuilt from
its definition in numpy longdouble (80-bit on x86: eps ~ 1.1e-19).

:func:`lumped_receptance_ld` solves ``(K + j w C - w^2 M) y = e_q`` by iterative
refinement in *curvature coordinates* u = D y (D = S^2 the curvature operator,
S the first difference, K = s D^T D). There the equation reads

    s u - mu G u = D^-T e_q,   G = D^-T M D^-1,   mu = (w^2 - j w alpha) / (1 + j w beta),

and ``s I - mu G`` has no N^4 ill-conditioning (its condition is the resonance
amplification only): G is applied by cumulative sums, with M in its factored
form ``(dm/4) T^T T + j S^T S`` so that no difference of large numbers is
formed. The residual is computed in longdouble; the corrections come from a
double-precision sparse LU (``scipy.sparse.linalg.splu``) of the band matrix,
used only as a preconditioner: its own accuracy does not enter the fixed point.

:func:`rayleigh_beam_receptance` is the continuum limit (N -> inf) of the lumped
model: the Rayleigh beam (Euler-Bernoulli with the rotary inertia rho I of the
'uniform' mass model), clamped-free, with the same Rayleigh damping.
"""

from __future__ import annotations

import numpy as np

LD = np.longdouble
CLD = np.clongdouble


def lumped_parameters(model):
    """(s, dm, jr) in longdouble from the beam's definition: K = s D^T D,
    M = (dm/4) T^T T + jr S^T S."""
    b = model.beam
    N = model.n_elements
    L, w, h = LD(b.length), LD(b.width), LD(b.thickness)
    E, rho = LD(b.youngs_modulus), LD(b.density)
    dL = L / N
    EI = E * w * h ** 3 / 12
    eta = (LD((N + 1) * (2 * N + 1)) / (2 * N * N) if model.stiffness_factor is None
           else LD(model.stiffness_factor))
    s = eta * EI / dL ** 3
    dm = rho * w * h * dL
    jr = dm * (dL * dL + h * h) / 12 / (dL * dL) if model.mass_model == "uniform" else LD(0)
    return s, dm, jr


def _cs(x):          # S^-1: cumulative sum from the clamp
    return np.cumsum(x, axis=0)


def _rcs(x):         # S^-T: cumulative sum from the free end
    return np.cumsum(x[::-1], axis=0)[::-1]


def lumped_receptance_ld(model, omega, q: int = 0, steps: int = 8, tol: float = 1e-18,
                         verbose: bool = False):
    """Full response vectors y(omega) (N, F) for a unit force on dof q (0-based).

    Returns (Y, converged, history): Y clongdouble, converged a mask of the
    frequencies whose last correction was below 1e-13 of the solution (where it
    is not, the preconditioner was not good enough and Y is not a reference),
    history the relative size of each correction (max over frequencies).
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    N = model.n_elements
    s, dm, jr = lumped_parameters(model)
    alpha, beta = LD(model.damping.alpha), LD(model.damping.beta)
    w = np.asarray(omega, dtype=LD)
    mu = (w * w - 1j * w * alpha) / (1 + 1j * w * beta)                 # (F,) clongdouble
    f = np.zeros(N, dtype=LD)
    f[q] = 1
    g = _rcs(_rcs(f)).astype(CLD)                                       # D^-T e_q

    def G(u):        # D^-T M D^-1 u, M = (dm/4) T^T T + jr S^T S, T = 2 I - S
        v = _cs(u)                                      # S^-1 u
        wv = _cs(2 * v - u)                             # T S^-2 u = (2 S^-1 - I) S^-1 u
        t = _rcs(_rcs(2 * wv) - wv)                     # (T S^-2)^T wv
        return (dm / 4) * t + jr * _rcs(v)

    # double-precision preconditioner (see below); M as the model assembles it
    D = sp.diags([np.ones(N), -2.0 * np.ones(N - 1), np.ones(N - 2)], [0, -1, -2],
                 shape=(N, N), format="csc")
    dmf, jrf, sf = float(dm), float(jr), float(s)
    A = dmf / 4 - jrf
    B = np.full(N, dmf / 2 + 2 * jrf)
    B[-1] = dmf / 4 + jrf
    M = sp.diags([np.full(N - 1, A), B, np.full(N - 1, A)], [-1, 0, 1], format="csc")
    # the correction solve works on the augmented sparse system
    #   [[-mu M, D^T], [D, -I/s]] [dy; s D dy] = [r; 0]
    # (D is triangular with cond ~ N^2, not N^4: a pivoted LU of it stays accurate
    # enough to converge where an LU of K + j w C - w^2 M is off by eps N^4 > 1)
    I = sp.identity(N, format="csc")
    lus = [spl.splu(sp.bmat([[-complex(m) * M, D.T], [D, -I / sf]], format="csc"))
           for m in mu]

    def precond(lu, rhs):
        return lu.solve(np.concatenate([rhs, np.zeros(N, complex)]))[:N]

    U = np.zeros((N, w.size), dtype=CLD)
    history = []
    for _ in range(steps):
        R = g[:, None] - (s * U - mu[None, :] * G(U))
        DtR = (R - 2 * np.vstack([R[1:], np.zeros((1, w.size), CLD)])
               + np.vstack([R[2:], np.zeros((2, w.size), CLD)]))            # D^T r
        dY = np.stack([precond(lu, np.ascontiguousarray(DtR[:, i].astype(complex)))
                       for i, lu in enumerate(lus)], axis=1).astype(CLD)
        dU = dY.copy()
        dU[1:] -= 2 * dY[:-1]
        dU[2:] += dY[:-2]                                                  # D dy
        U += dU
        relf = np.max(np.abs(dU), axis=0) / np.max(np.abs(U), axis=0)
        rel = float(np.max(relf))
        last = relf
        if verbose:
            print(relf.astype(float))
        history.append(rel)
        if rel < tol:
            break
    Y = _cs(_cs(U))
    return Y / (1 + 1j * w * beta)[None, :], last < 1e-13, history


def rayleigh_beam_receptance(beam, alpha, beta, omega, x_force, x_response,
                             rotary: bool = True, dps: int = 40):
    """Clamped-free Rayleigh beam: w(x_response) per unit force at x_force [m/N].

    ``EI (1 + j w beta) w'''' + mu rho I w'' - mu rho A w = f`` with
    ``mu = w^2 - j w alpha`` (C = alpha M + beta K of the continuum); clamp
    w = w' = 0, free end w'' = 0 and ``EI (1 + j w beta) w''' + mu rho I w' = 0``.
    Solved in mpmath (dps digits) from the four exponential solutions on each
    side of the force with the jump conditions (w, w', w'' continuous, the
    shear jumps by the force).
    """
    import mpmath as mp

    out = []
    with mp.workdps(dps):
        L, b, h = mp.mpf(beam.length), mp.mpf(beam.width), mp.mpf(beam.thickness)
        E, rho = mp.mpf(beam.youngs_modulus), mp.mpf(beam.density)
        EI, rA = E * b * h ** 3 / 12, rho * b * h
        rI = rho * b * h ** 3 / 12 if rotary else mp.mpf(0)
        a, xf, xr = mp.mpf(alpha), mp.mpf(x_force), mp.mpf(x_response)
        for wv in np.atleast_1d(omega):
            wv = mp.mpf(float(wv))
            mu = wv * wv - 1j * wv * a
            Es = EI * (1 + 1j * wv * mp.mpf(beta))
            # Es k^4 + mu rI k^2 - mu rA = 0 in k^2 (w = exp(k x))
            p, qq = mu * rI / Es, -mu * rA / Es
            disc = mp.sqrt(p * p - 4 * qq)
            k2 = [(-p + disc) / 2, (-p - disc) / 2]
            ks = []
            for z in k2:
                r = mp.sqrt(z)
                ks += [r, -r]
            # unknowns: 4 coefficients left of the force (0..xf), 4 right (xf..L)
            # basis exp(k (x - x0)) with x0 = 0 left, x0 = L right (bounded growth)
            def d(k, n, x, x0):
                return k ** n * mp.exp(k * (x - x0))
            A = mp.matrix(8, 8)
            rhs = mp.matrix(8, 1)
            for j, k in enumerate(ks):
                A[0, j] = d(k, 0, 0, 0)                      # w(0) = 0
                A[1, j] = d(k, 1, 0, 0)                      # w'(0) = 0
                A[2, 4 + j] = d(k, 2, L, L)                  # w''(L) = 0
                A[3, 4 + j] = Es * d(k, 3, L, L) + mu * rI * d(k, 1, L, L)   # shear(L) = 0
                for n in range(3):                           # continuity of w, w', w''
                    A[4 + n, j] = d(k, n, xf, 0)
                    A[4 + n, 4 + j] = -d(k, n, xf, L)
                # jump: -(Es w''' + mu rI w')|_{xf-}^{xf+} ... the shear V = -(Es w''' +
                # mu rI w') jumps by -f at a downward... sign fixed by the static check
                A[7, j] = -(Es * d(k, 3, xf, 0) + mu * rI * d(k, 1, xf, 0))
                A[7, 4 + j] = Es * d(k, 3, xf, L) + mu * rI * d(k, 1, xf, L)
            rhs[7] = 1
            c = mp.lu_solve(A, rhs)
            if xr <= xf:
                val = sum(c[j] * mp.exp(ks[j] * xr) for j in range(4))
            else:
                val = sum(c[4 + j] * mp.exp(ks[j] * (xr - L)) for j in range(4))
            out.append(complex(val))
    return np.array(out)


def lumped_chain_mp(model, omega, q: int, r: int, dps: int = 50):
    """H_{r+1, q+1} of the lumped beam by the transfer matrix in differences, in mpmath.

    The interior rows of ``(K + j w C - w^2 M) y = e_q`` are one recurrence for
    X_n = (y, del y, del^2 y, del^3 y)_n (backward differences): X_{c+2} = T X_{c+1}
    + 1 f_c / s, ``T = J + 1 eps^T``; the clamp leaves the curvature and its
    difference at node 2 free, the two free-end rows fix them. Here T^(N-2) is a
    plain ``dps``-digit matrix power of the model's definition (no splitting):
    the reference for the double-precision chain solve and, with
    :func:`lumped_receptance_ld` (another formulation), for the banded paths.
    """
    import mpmath as mp

    N = model.n_elements
    s, dm, jr = lumped_parameters(model)
    out = []
    with mp.workdps(dps):
        s, dm, jr = mp.mpf(str(s)), mp.mpf(str(dm)), mp.mpf(str(jr))
        A = dm / 4 - jr
        al, be = mp.mpf(model.damping.alpha), mp.mpf(model.damping.beta)
        lo, hi = min(q, r), max(q, r)        # reciprocity: force on the farther row
        for wv in np.atleast_1d(omega):
            wv = mp.mpf(float(wv))
            mu = (wv * wv - 1j * wv * al) / (1 + 1j * wv * be)
            e = [mu * dm / s, -mu * dm / s, mu * A / s, 0]
            T = mp.matrix(4, 4)
            for i in range(4):
                for j in range(4):
                    T[i, j] = (1 if j >= i else 0) + e[j]
            v2, v3, one = mp.matrix([3, 2, 1, 0]), mp.matrix([-2, -1, 0, 1]), mp.matrix([1] * 4)
            R1 = mp.matrix([[-mu * dm / s, mu * dm / s, -1 - mu * A / s, -1]])   # row N-1
            R2 = mp.matrix([[-mu * dm / (2 * s), mu * A / s, 1, 0]])           # row N
            TN = T ** (N - 2)
            a1, a2 = (R1 * TN * v2)[0], (R2 * TN * v2)[0]
            b1, b2 = (R1 * TN * v3)[0], (R2 * TN * v3)[0]
            if hi <= N - 3:
                P = T ** (N - 3 - hi) * one
                g1, g2 = -(R1 * P)[0] / s, -(R2 * P)[0] / s
            else:
                g1, g2 = (1 / s, 0) if hi == N - 2 else (0, 1 / s)
            det = a1 * b2 - b1 * a2
            c2, c3 = (g1 * b2 - b1 * g2) / det, (a1 * g2 - g1 * a2) / det
            if lo == 0:
                y = c2 - c3
            elif lo == 1:
                y = 3 * c2 - 2 * c3
            else:
                Tl = T ** (lo - 1)
                y = (Tl * (c2 * v2 + c3 * v3))[0]
            out.append(complex(y / (1 + 1j * wv * be)))
    return np.array(out)
