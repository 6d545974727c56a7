"""Independent high-precision references shared by tests and benchmarks.

Nothing here calls beamavc's solvers: the lumped model is rebuilt from its
definition (eq. 2-13) in mpmath arithmetic.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np


def lumped_fundamental_mp(n_elements: int, mass_model: str = "uniform", dps: int = 30,
                          length=0.5, width=0.04, thickness=0.005, youngs_modulus=2.14e11,
                          density=7850.0, eta=None, iterations: int | None = None):
    """omega_1^2 of the lumped model by inverse (power) iteration in mpmath [rad^2/s^2].

    The flexibility K^-1 is applied as the four cumulative sums of its
    definition (exact in rational arithmetic up to mp rounding), M as the
    tridiagonal of eq. 9; convergence ratio (omega_1/omega_2)^2 ~ 1/39.
    """
    with mp.workdps(dps):
        N = n_elements
        L, b, h = mp.mpf(length), mp.mpf(width), mp.mpf(thickness)
        E, rho = mp.mpf(youngs_modulus), mp.mpf(density)
        dL = L / N
        EI = E * b * h ** 3 / 12
        eta = mp.mpf((N + 1) * (2 * N + 1)) / (2 * N * N) if eta is None else mp.mpf(eta)
        c = eta * EI / dL ** 3
        dm = rho * b * h * dL
        dJ = dm * (dL ** 2 + h ** 2) / 12 if mass_model == "uniform" else mp.mpf(0)
        A = dm / 4 - dJ / dL ** 2
        B = 2 * (dm / 4 + dJ / dL ** 2)

        def mass(x):
            y = [None] * N
            for i in range(N):
                d = B if i < N - 1 else B / 2
                s = d * x[i]
                if i > 0:
                    s += A * x[i - 1]
                if i < N - 1:
                    s += A * x[i + 1]
                y[i] = s
            return y

        def flex(f):
            z = list(f)
            for _ in range(2):   # S^-T: reverse cumulative sums
                acc = mp.mpf(0)
                for i in range(N - 1, -1, -1):
                    acc += z[i]
                    z[i] = acc
            for _ in range(2):   # S^-1: cumulative sums
                acc = mp.mpf(0)
                for i in range(N):
                    acc += z[i]
                    z[i] = acc
            return [v / c for v in z]

        x = [mp.mpf(i + 1) ** 2 for i in range(N)]
        iterations = iterations or int(dps / 1.5) + 5
        mu = mp.mpf(0)
        for _ in range(iterations):
            Mx = mass(x)
            y = flex(Mx)
            num = mp.fsum(a * b_ for a, b_ in zip(Mx, y))      # x^T M K^-1 M x
            den = mp.fsum(a * b_ for a, b_ in zip(Mx, x))      # x^T M x
            mu = num / den
            scale = max(abs(v) for v in y)
            x = [v / scale for v in y]
        return 1 / mu


def mp_release_tip_response(model, td, times, dps=30, modal=None, guesses=None):
    """Tip displacement of the release test under F_1 = -T_D v_N, in extended precision.

    Closed-loop poles mu solve the secular equation 1 = sum_i u_i v_i / (mu -
    lambda_i) in the open-loop eigenbasis (closed form per mode); eigenvectors
    (mu - Lambda)^-1 u and v^T (mu - Lambda)^-1. Only the modal data (omega_n,
    zeta_n, v_n) come from beamavc. At time t the poles with Re(mu) t < -40
    are left out (their terms are below e^-40). Used by the tests and the benchmarks.
    ``modal``: optional (omega, zeta, row of node 1, row of node N, q0) instead of
    the model's complete modes and ``q0 = V^T M y0``; ``guesses``: optional starts
    of the closed-loop poles (default: dense eigenvalues of the 2N x 2N loop, which
    a large N cannot afford; each start is refined by Newton in ``dps`` digits).
    """
    from beamavc.simulation import release_state

    N = model.n_nodes
    if modal is None:
        modes = model.modes()
        w, z, V = modes.omega, model.damping.ratios(modes.omega), modes.shapes
        y0 = release_state(model).displacement
        q0 = V.T @ (model.mass_matrix @ y0)
        row1, rowN = V[0], V[N - 1]
    else:
        # given modal data: (omega, zeta, row of node 1, row of node N, q0), e.g. the
        # row-only modes of a large model with q0 = V^T f / omega^2
        w, z, row1, rowN, q0 = (np.asarray(a, dtype=float) for a in modal)
    out = []
    with mp.workdps(dps):
        lam, uu, vv, cc, x0t = [], [], [], [], []
        for n in range(N):
            wn, zn = mp.mpf(float(w[n])), mp.mpf(float(z[n]))
            if zn < 1:
                wd = wn * mp.sqrt(1 - zn ** 2)
                roots = [mp.mpc(-zn * wn, wd), mp.mpc(-zn * wn, -wd)]
            else:
                sq = wn * mp.sqrt(zn ** 2 - 1)
                roots = [-zn * wn + sq, -zn * wn - sq]
            for a, b in (roots, roots[::-1]):
                # eigvec e_q + a e_q'; reciprocal row (b e_q - e_q') / (b - a)
                uu.append(-mp.mpf(float(row1[n])) / (b - a))          # Y_i B, B = V_1n e_q'
                vv.append(-td * mp.mpf(float(rowN[n])) * a)       # K C X_i, C = V_Nn e_q'
                cc.append(mp.mpf(float(rowN[n])))                 # tip row X_i
                x0t.append(b * mp.mpf(float(q0[n])) / (b - a))        # Y_i x0 (q'(0) = 0)
                lam.append(a)

        def h(mu):
            return 1 - mp.fsum(u * v / (mu - la) for u, v, la in zip(uu, vv, lam))

        if guesses is None:
            M = np.diag(np.array(lam, dtype=complex)) + np.outer(
                np.array(uu, dtype=complex), np.array(vv, dtype=complex))
            guesses = np.linalg.eigvals(M)
        guesses = np.asarray(guesses, dtype=complex)
        tmax = max(float(t) for t in times if t > 0) if any(t > 0 for t in times) else 1.0
        tmin = min([float(t) for t in times if t > 0] or [tmax])
        terms = []
        def newton(g):
            # Newton with the exact derivative h'(mu) = sum u v / (mu - lambda)^2 (findroot's
            # secant default can stall at N = 1000, where |lambda| spans 1e2..2e10)
            mu = mp.mpc(g.real, g.imag)
            for _ in range(60):
                r = [u * v / (mu - la) for u, v, la in zip(uu, vv, lam)]
                f = 1 - mp.fsum(r)
                df = mp.fsum(x / (mu - la) for x, la in zip(r, lam))
                step = f / df
                mu -= step
                if abs(step) <= mp.mpf(10) ** (-dps + 3) * abs(mu):
                    return mu
            raise ValueError(f"secular Newton did not converge from {g}")

        for g in guesses[guesses.real * tmin > -40]:
            try:
                mu = newton(g)
            except ValueError:
                mu = mp.findroot(h, mp.mpc(g.real, g.imag))
            rr = [u / (mu - la) for u, la in zip(uu, lam)]
            ll = [v / (mu - la) for v, la in zip(vv, lam)]
            nrm = mp.fsum(a * b for a, b in zip(ll, rr))
            amp = (mp.fsum(c * a for c, a in zip(cc, rr))
                   * mp.fsum(a * b for a, b in zip(ll, x0t)) / nrm)
            terms.append((mu, amp))
        for t in times:
            tt = mp.mpf(float(t))
            out.append(float(mp.fsum((amp * mp.exp(mu * tt)).real for mu, amp in terms
                                     if float(mp.re(mu)) * float(t) > -40 or t == 0)))
    return np.array(out)
