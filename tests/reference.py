"""Independent high-precision references shared by tests and benchmarks.

Nothing here calls beamavc's solvers: the lumped model is rebuilt from its
definition (eq. 2-13) in mpmath arithmetic.
"""

from __future__ import annotations

import mpmath as mp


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
