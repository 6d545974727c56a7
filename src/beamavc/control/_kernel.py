"""Numerical kernel of a feedback loop with one scalar gain (internal).

A loop is a plant P (force at the actuator -> the signals the controller
reads), a fixed controller part K_f and a variable part K_v, with

    F_q = w - z^-d (K_f + g K_v) y,

w an external force at the actuator and d the computation delay (sampled
loops only). Its characteristic equation is ``1 + g L0 = 0`` with

    L0 = z^-d K_v P / (1 + z^-d K_f P)

(s instead of z for a continuous loop). Two independent views are kept:

* the *frequency response* L0(j omega) (or L0(e^{j theta})), evaluated
  from the modal sum of the plant in O(modes) per frequency, and
* the *state matrix* of the closed loop for any g (eigenvalues).

No transfer-function polynomial of the plant is ever formed.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..statespace import StateSpace

_DERIVED = ("displacement", "velocity", "acceleration")


def signal_rows(P_disp: StateSpace, signals) -> tuple[np.ndarray, np.ndarray]:
    """C, D rows of the given signals from a displacement-output plant.

    velocity = C_y A x (C_y B = 0), acceleration = C_v A x + C_v B F.
    """
    A, B, Cy = P_disp.A, P_disp.B, P_disp.C
    Cv, Dv = Cy @ A, Cy @ B
    Ca, Da = Cv @ A, Cv @ B
    rows = {"displacement": (Cy, np.zeros_like(Dv)), "velocity": (Cv, Dv),
            "acceleration": (Ca, Da)}
    C = np.vstack([rows[s][0] for s in signals])
    D = np.vstack([rows[s][1] for s in signals])
    return C, D


def parallel(fixed: StateSpace | None, variable: StateSpace, g: float):
    """(A, B, C, D) of fixed + g * variable (same inputs, scalar output)."""
    if fixed is None:
        return variable.A, variable.B, g * variable.C, g * variable.D
    A = sla.block_diag(fixed.A, variable.A)
    B = np.vstack([fixed.B, variable.B])
    C = np.hstack([fixed.C, g * variable.C])
    D = fixed.D + g * variable.D
    return A, B, C, D


def interconnect(plant, sensor, ctrl, delay: int = 0):
    """Closed loop of plant (A,B,C,D), sensor rows (Cs, Ds) and controller (Ak,Bk,Ck,Dk).

    F = w - u (d = 0) or F = w - u[k-d] (d >= 1, discrete: shift register
    states after the controller states). Returns (A, B, C, D) with input w
    and output the sensor signal; states [plant, controller, delay line].
    """
    A, B, C, D = plant
    Cs, Ds = sensor
    Ak, Bk, Ck, Dk = ctrl
    n, nk = A.shape[0], Ak.shape[0]
    if delay == 0:
        e = 1.0 / (1.0 + (Dk @ D)[0, 0])
        # u = e (Ck xk + Dk C x + Dk D w)
        Ux = e * (Dk @ C)
        Uk = e * Ck
        Uw = e * (Dk @ D)
        Fx, Fk, Fw = -Ux, -Uk, 1.0 - Uw          # F = w - u
        Acl = np.block([[A + B @ Fx, B @ Fk],
                        [Bk @ (C + D @ Fx), Ak + Bk @ D @ Fk]])
        Bcl = np.vstack([B @ Fw, Bk @ (D @ Fw)])
        Ccl = np.hstack([Cs + Ds @ Fx, Ds @ Fk])
        Dcl = Ds @ Fw
        return Acl, Bcl, Ccl, Dcl
    d = delay
    N = n + nk + d
    Acl = np.zeros((N, N))
    Bcl = np.zeros((N, 1))
    # F = w - z_d ; y = C x + D F
    iz = n + nk + d - 1
    Acl[:n, :n] = A
    Acl[:n, iz] -= B[:, 0]
    Bcl[:n] = B
    Acl[n:n + nk, :n] = Bk @ C
    Acl[n:n + nk, n:n + nk] = Ak
    Acl[n:n + nk, iz] -= (Bk @ D)[:, 0]
    Bcl[n:n + nk] = Bk @ D
    # z_1+ = u = Ck xk + Dk y
    i1 = n + nk
    Acl[i1, :n] = (Dk @ C)[0]
    Acl[i1, n:n + nk] = Ck[0]
    Acl[i1, iz] -= (Dk @ D)[0, 0]
    Bcl[i1] = (Dk @ D)[0, 0]
    for j in range(1, d):
        Acl[i1 + j, i1 + j - 1] = 1.0
    Ccl = np.zeros((Cs.shape[0], N))
    Ccl[:, :n] = Cs
    Ccl[:, iz] -= Ds[:, 0]
    Dcl = Ds.copy()
    return Acl, Bcl, Ccl, Dcl


def zoh_modal(omega, zeta, Ts):
    """Exact ZOH of the modal blocks [[0, 1], [-w^2, -2 z w]] with input [0, 1].

    Returns Phi (m, 2, 2) and gamma (m, 2): x[k+1] = Phi x[k] + gamma b F[k].
    """
    m = omega.size
    M = np.zeros((m, 3, 3))
    M[:, 0, 1] = 1.0
    M[:, 1, 0] = -omega ** 2
    M[:, 1, 1] = -2 * zeta * omega
    M[:, 1, 2] = 1.0
    E = sla.expm(M * Ts)
    return E[:, :2, :2], E[:, :2, 2]


def zoh(A, B, Ts):
    """Exact ZOH (Phi, Gamma) from expm of the augmented matrix [[A, B], [0, 0]] Ts."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def tustin(sys: StateSpace, Ts: float) -> StateSpace:
    """Bilinear (Tustin) discretisation of a small controller, s = 2/Ts (z-1)/(z+1)."""
    if sys.n_states == 0:
        return StateSpace(sys.A, sys.B, sys.C, sys.D, dt=Ts)
    n = sys.n_states
    I = np.eye(n)
    a = Ts / 2.0
    Minv = np.linalg.inv(I - a * sys.A)
    Ad = Minv @ (I + a * sys.A)
    Bd = Minv @ sys.B * Ts
    Cd = sys.C @ Minv
    Dd = sys.D + sys.C @ Minv @ sys.B * a
    return StateSpace(Ad, Bd, Cd, Dd, dt=Ts)


def zoh_controller(sys: StateSpace, Ts: float) -> StateSpace:
    """ZOH-equivalent discretisation of a small controller."""
    if sys.n_states == 0:
        return StateSpace(sys.A, sys.B, sys.C, sys.D, dt=Ts)
    Phi, Gam = zoh(sys.A, sys.B, Ts)
    return StateSpace(Phi, Gam, sys.C, sys.D, dt=Ts)


def z_to_s(z, sample_time: float) -> np.ndarray:
    """Map z-plane poles to s = ln(z) / Ts [rad/s] (principal branch).

    A pole at z = 0 (a pure delay) maps to s = -inf + 0j, without a
    divide-by-zero warning.
    """
    z = np.asarray(z).astype(complex)
    zero = z == 0
    s = np.log(np.where(zero, 1.0, z)) / sample_time
    return np.where(zero, complex(-np.inf, 0.0), s)


def small_response(sys: StateSpace | None, s: np.ndarray) -> np.ndarray | None:
    """Frequency response (F, 1, p) of a small controller at complex points s."""
    if sys is None:
        return None
    return sys.evaluate(s)


class Kernel:
    """Closed-loop algebra of one loop (continuous or sampled); see the module docstring."""

    def __init__(self, P_disp: StateSpace, signals, sensor_signal: str, fixed, variable,
                 sample_time=None, delay=0, discretisation="tustin"):
        self.P_disp = P_disp
        self.signals = tuple(signals)
        C, D = signal_rows(P_disp, self.signals)
        Cs, Ds = signal_rows(P_disp, (sensor_signal,))
        self.A, self.B, self.C, self.D = P_disp.A, P_disp.B, C, D
        self.Cs, self.Ds = Cs, Ds
        self.Ts = sample_time
        self.delay = int(delay)
        self.modal = P_disp.modes is not None
        if self.modal:
            self.omega = np.asarray(P_disp.modes.omega, dtype=float)
            self.zeta = np.asarray(P_disp.damping_ratios, dtype=float)
            m = self.omega.size
            self.b = self.B[m:, 0]                 # V_q (modal input)
        if sample_time is None:
            self.fixed, self.variable = fixed, variable
            return
        disc = tustin if discretisation == "tustin" else zoh_controller
        self.fixed = None if fixed is None else disc(fixed, sample_time)
        self.variable = disc(variable, sample_time)
        if self.modal:
            Phi, gam = zoh_modal(self.omega, self.zeta, sample_time)
            self._Phi_blocks, self._gam = Phi, gam
            m = self.omega.size
            Ad = np.zeros((2 * m, 2 * m))
            i = np.arange(m)
            Ad[i, i] = Phi[:, 0, 0]
            Ad[i, m + i] = Phi[:, 0, 1]
            Ad[m + i, i] = Phi[:, 1, 0]
            Ad[m + i, m + i] = Phi[:, 1, 1]
            Bd = np.concatenate([gam[:, 0] * self.b, gam[:, 1] * self.b])[:, None]
            self.Ad, self.Bd = Ad, Bd
        else:
            self.Ad, self.Bd = zoh(self.A, self.B, sample_time)

    # ------------------------------------------------------------ properties
    @property
    def is_discrete(self) -> bool:
        return self.Ts is not None

    # ------------------------------------------------------------ state space
    def controller(self, g: float):
        return parallel(self.fixed, self.variable, g)

    def system(self, g: float):
        """(A, B, C, D) of the closed loop at gain g (input w, output the sensor signal)."""
        if self.is_discrete:
            plant = (self.Ad, self.Bd, self.C, self.D)
            return interconnect(plant, (self.Cs, self.Ds), self.controller(g), self.delay)
        return interconnect((self.A, self.B, self.C, self.D), (self.Cs, self.Ds),
                            self.controller(g), 0)

    def poles(self, g: float) -> np.ndarray:
        """All closed-loop eigenvalues at gain g (the last few are cached)."""
        g = float(g)
        cache = self.__dict__.setdefault("_poles_cache", {})
        if g not in cache:
            if len(cache) >= 8:
                cache.pop(next(iter(cache)))
            lam = sla.eigvals(self.system(g)[0], check_finite=False)
            lam.flags.writeable = False
            cache[g] = lam
        return cache[g]

    def growth(self, g: float) -> float:
        """Stability measure: max Re(s) [1/s] (continuous) or max |z| - 1 (discrete)."""
        lam = self.poles(g)
        if lam.size == 0:
            return -np.inf
        if self.is_discrete:
            return float(np.max(np.abs(lam)) - 1.0)
        return float(np.max(lam.real))

    def growth_tolerance(self, g: float = 0.0) -> float:
        """Absolute tolerance below which ``growth`` counts as zero (marginal)."""
        if self.is_discrete:
            return 1e-10
        scale = np.max(np.abs(self.poles(g))) if self.A.size else 1.0
        return 1e-12 * max(scale, 1.0)

    # ------------------------------------------------------------ structured eigenvalues
    @property
    def rank_one(self) -> bool:
        """Continuous modal plant with a static controller: A_cl = A + B f^T (rank one)."""
        return (not self.is_discrete and self.modal and self.variable.n_states == 0
                and (self.fixed is None or self.fixed.n_states == 0))

    def open_loop_poles(self) -> np.ndarray:
        """Poles of the modal plant alone (analytic, -zeta w +- j w sqrt(1 - zeta^2))."""
        w, z = self.omega, self.zeta
        r = np.sqrt((z * z - 1.0).astype(complex))
        return np.concatenate([w * (-z + r), w * (-z - r)])

    def _feedback_row(self, g: float) -> np.ndarray:
        Dk = self.controller(g)[3]                        # (1, ny)
        e = 1.0 / (1.0 + (Dk @ self.D)[0, 0])
        return -e * (Dk @ self.C)[0]                      # A_cl = A + B f^T

    def eigenvalue_near(self, g: float, sigma: complex, max_iter: int = 60) -> complex:
        """The eigenvalue of A_cl(g) nearest ``sigma`` by shift-invert iteration.

        Needs :attr:`rank_one`. Each step solves (A - sigma I + B f^T) y = x
        with the 2 x 2 modal blocks of A and the Sherman-Morrison formula:
        O(n) per step, no dense matrix is formed.
        """
        w, z = self.omega, self.zeta
        m = w.size
        f = self._feedback_row(g)
        det = sigma * sigma + 2 * z * w * sigma + w * w

        def block_solve(y):
            y1, y2 = y[:m], y[m:]
            return np.concatenate([((-2 * z * w - sigma) * y1 - y2) / det,
                                   (w * w * y1 - sigma * y2) / det])

        wv = block_solve(self.B[:, 0].astype(complex))
        denom = 1.0 + f @ wv

        def solve(y):
            zz = block_solve(y)
            return zz - wv * ((f @ zz) / denom)

        x = wv / np.linalg.norm(wv)
        lam = sigma
        for _ in range(max_iter):
            y = solve(x)
            mu = np.vdot(x, y) / np.vdot(x, x)
            new = sigma + 1.0 / mu
            x = y / np.linalg.norm(y)
            if abs(new - lam) <= 1e-15 * abs(new):
                return complex(new)
            lam = new
        return complex(lam)

    # ------------------------------------------------------------ frequency domain
    def plant_response(self, x: np.ndarray, with_scale: bool = False):
        """P at s = j x (continuous, x = omega [rad/s]) or z = e^{j x} (discrete, x = theta).

        Shape (F, ny). With ``with_scale`` also the sum of the magnitudes of
        the modal terms (F,), the scale of the rounding error of the sum.
        """
        x = np.asarray(x, dtype=float)
        if not self.modal:
            if self.is_discrete:
                sys = StateSpace(self.Ad, self.Bd, self.C, self.D, dt=self.Ts)
                P = sys.frequency_response(x / self.Ts)[:, :, 0]
            else:
                P = StateSpace(self.A, self.B, self.C, self.D).frequency_response(x)[:, :, 0]
            return (P, np.sum(np.abs(P), axis=1)) if with_scale else P
        m = self.omega.size
        Cq, Cv = self.C[:, :m], self.C[:, m:]
        if not self.is_discrete:
            s = 1j * x[:, None]
            H = self.b[None, :] / (s ** 2 + 2 * self.zeta * self.omega * s + self.omega ** 2)
            P = H @ Cq.T + (s * H) @ Cv.T + self.D[:, 0][None, :]
            if with_scale:
                sc = np.abs(H) @ np.abs(Cq).T + np.abs(s * H) @ np.abs(Cv).T
                return P, np.sum(sc, axis=1) + np.sum(np.abs(self.D))
            return P
        z = np.exp(1j * x)[:, None]
        Pb = self._Phi_blocks
        a, bb, c, d = Pb[:, 0, 0], Pb[:, 0, 1], Pb[:, 1, 0], Pb[:, 1, 1]
        g0, g1 = self._gam[:, 0], self._gam[:, 1]
        det = (z - a) * (z - d) - bb * c
        x0 = ((z - d) * g0 + bb * g1) / det      # (zI - Phi)^-1 gamma
        x1 = (c * g0 + (z - a) * g1) / det
        P = (x0 * self.b) @ Cq.T + (x1 * self.b) @ Cv.T + self.D[:, 0][None, :]
        if with_scale:
            sc = np.abs(x0 * self.b) @ np.abs(Cq).T + np.abs(x1 * self.b) @ np.abs(Cv).T
            return P, np.sum(sc, axis=1) + np.sum(np.abs(self.D))
        return P

    def point(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.exp(1j * x) if self.is_discrete else 1j * x

    def loop_response(self, x: np.ndarray, with_floor: bool = False):
        """L0 at the points x (see the module docstring), shape (F,).

        With ``with_floor`` also a bound on its rounding error (F,): values
        of |L0| below it carry no significant digit.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        P, sc = self.plant_response(x, with_scale=True)   # (F, ny)
        pts = self.point(x)
        Kv = small_response(self.variable, pts)[:, 0, :]  # (F, ny)
        delay = pts ** (-self.delay) if self.delay else 1.0
        num = delay * np.sum(Kv * P, axis=1)
        floor = 1e-13 * np.max(np.abs(Kv), axis=1) * sc
        if self.fixed is not None:
            Kf = small_response(self.fixed, pts)[:, 0, :]
            den = 1.0 + delay * np.sum(Kf * P, axis=1)
            num = num / den
            floor = floor / np.abs(den)
        return (num, floor) if with_floor else num

    def resonances(self):
        """(centres, half-widths) of the resonances on the frequency axis x."""
        if not self.modal:
            lam = np.linalg.eigvals(self.A)
            w = np.abs(lam)
            zw = np.maximum(np.abs(lam.real), 1e-9 * np.maximum(w, 1.0))
        else:
            w = self.omega
            zw = np.maximum(self.zeta * w, 1e-9 * w)
        cw = [w, zw]
        for sys in (self.fixed, self.variable):
            if sys is not None and sys.n_states:
                lam = np.linalg.eigvals(sys.A)
                if self.is_discrete:
                    lam = z_to_s(lam, self.Ts)
                    lam = lam[np.isfinite(lam)]          # delay poles z = 0: no resonance
                cw[0] = np.concatenate([cw[0], np.abs(lam)])
                cw[1] = np.concatenate([cw[1], np.maximum(np.abs(lam.real),
                                                          1e-9 * np.maximum(np.abs(lam), 1))])
        w, zw = cw
        if not self.is_discrete:
            return w, zw
        th = np.mod(w * self.Ts, 2 * np.pi)
        th = np.where(th > np.pi, 2 * np.pi - th, th)
        return th, zw * self.Ts
