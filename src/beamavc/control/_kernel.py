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

from .._validation import check_choice, check_int
from ..lti import stability
from ..lti.discretise import tustin, zoh, zoh_modal, zoh_system
from ..lti.statespace import StateSpace
from .closed_loop import (
    assemble_closed_loop,
    check_finite_state_matrix,
    closed_loop_state_matrix,
    parallel,
)

_DERIVED = ("displacement", "velocity", "acceleration")
#: how a continuous controller is discretised in a sampled loop
DISCRETISATIONS = ("tustin", "zoh")


#: offsets of the grid points about a resonance, in half-power half-widths
RESONANCE_OFFSETS = np.array([-40, -15, -6, -3, -1.5, -0.8, -0.4, -0.15, 0.0, 0.15, 0.4, 0.8,
                              1.5, 3, 6, 15, 40], dtype=float)


def resonance_grid(centres, widths, is_discrete: bool) -> np.ndarray:
    """THE frequency grid of the loop analyses (critical gain, margins, MIMO loci).

    Dense around every resonance (``centres`` +- ``widths`` times
    :data:`RESONANCE_OFFSETS`; an overdamped mode, width >= centre, adds its
    centre only), a log grid of 20 points per decade from 1/100
    of the lowest to 100 times the highest resonance and the geometric mid-points
    between resonances (continuous: x = omega [rad/s]); 801 points over
    [0, pi] plus the resonances for a sampled loop (x = theta = omega Ts).
    Callers refine it adaptively where the response turns quickly.
    """
    centres = np.asarray(centres, dtype=float)
    widths = np.asarray(widths, dtype=float)
    ok = np.isfinite(centres) & (centres > 0)
    centres, widths = centres[ok], widths[ok]
    # a half-width of at least the centre (continuous: an overdamped mode, zeta >= 1)
    # is no resonance peak: its centre only (the log grid and the refinement cover it)
    peak = np.ones(centres.size, bool) if is_discrete else widths < centres
    pts = [(centres[peak, None] + widths[peak, None] * RESONANCE_OFFSETS[None, :]).ravel(),
           centres[~peak]]
    if is_discrete:
        pts.append(np.linspace(0.0, np.pi, 801))
        x = np.concatenate(pts)
        x = x[(x >= 0) & (x <= np.pi)]
    else:
        lo = max(centres.min() / 100.0, 1e-6) if centres.size else 1e-3
        hi = centres.max() * 100.0 if centres.size else 1e6
        pts.append(np.geomspace(lo, hi, int(20 * np.log10(hi / lo)) + 2))
        if centres.size > 1:
            c = np.sort(centres)
            pts.append(np.sqrt(c[1:] * c[:-1]))
        x = np.concatenate(pts)
        x = x[x > 0]
    return np.unique(x)


def check_loop_timing(loop, delay_hint: str = "") -> None:
    """Validate and store the sampling options of a frozen loop (FeedbackLoop, SISO or MIMO).

    ``sample_time`` [s] (> 0 or None), ``delay_samples`` (>= 0; needs a
    sample time), ``discretisation`` (one of :data:`DISCRETISATIONS`) and
    ``n_modes`` (None or 1..n_dof of ``loop.model``); ``delay_hint`` ends the
    message of a delay without a sample time.
    """
    if loop.sample_time is not None:
        from .._validation import check_sample_period

        object.__setattr__(loop, "sample_time",
                           check_sample_period("sample_time", loop.sample_time))
    object.__setattr__(loop, "delay_samples", check_int("delay_samples", loop.delay_samples, 0))
    if loop.delay_samples:  # the delay line enlarges the (dense) closed-loop state
        from .._memory import check_memory, estimate_dense

        n_x = 2 * int(loop.model.n_dof) + int(loop.delay_samples) + 2
        check_memory(f"a closed loop with {loop.delay_samples} delay samples "
                     f"({n_x} states)", estimate_dense(n_x, copies=4),
                     "use fewer delay samples (a longer sample time)")
    if loop.delay_samples and loop.sample_time is None:
        raise ValueError(f"delay_samples = {loop.delay_samples} needs a sample_time"
                         + delay_hint)
    object.__setattr__(loop, "discretisation",
                       check_choice("discretisation", loop.discretisation, DISCRETISATIONS))
    if loop.n_modes is not None:
        object.__setattr__(loop, "n_modes",
                           check_int("n_modes", loop.n_modes, 1, loop.model.n_dof))


def signal_rows(P_disp: StateSpace, signals) -> tuple[np.ndarray, np.ndarray]:
    """C, D rows of the given signals from a displacement-output plant.

    velocity = C_y A x (C_y B = 0), acceleration = C_v A x + C_v B F. A
    force-type signal ('force', 'strain', 'charge', 'voltage') is the
    displacement-level output itself, with the plant's feed-through D (e.g.
    the stiffness k_a of an active strut read by its force sensor); its
    rates are refused while D != 0 (s D is not proper).
    """
    B, Cy = P_disp.B, P_disp.C
    Dy = np.asarray(P_disp.D, dtype=float).reshape(Cy.shape[0], B.shape[1])
    Cv, Dv = P_disp.times_state(Cy), Cy @ B         # C A without forming a modal A
    Ca, Da = P_disp.times_state(Cv), Cv @ B
    level = (Cy, Dy)
    rows = {"displacement": level, "velocity": (Cv, Dv), "acceleration": (Ca, Da),
            "force": level, "strain": level, "charge": level, "voltage": level}
    for sig in signals:
        if sig in ("velocity", "acceleration") and np.any(Dy):
            raise ValueError(f"the controller reads the sensor's {sig}, but the sensor has a "
                             f"feed-through from the actuator (D = {Dy.ravel()[0]:.6g}, e.g. "
                             "an active strut's force): its rate is not a proper signal; "
                             "use a controller on the signal itself (IntegralForceFeedback)")
    C = np.vstack([rows[s][0] for s in signals])
    D = np.vstack([rows[s][1] for s in signals])
    return C, D


def small_response(sys: StateSpace | None, s: np.ndarray) -> np.ndarray | None:
    """Frequency response (F, 1, p) of a small controller at complex points s."""
    if sys is None:
        return None
    return sys.evaluate(s)


#: closed-loop states from which the poles of a continuous modal loop are the certified
#: roots of its secular equation (:mod:`beamavc.control.secular`) instead of dense
#: eigenvalues
SECULAR_POLES_ABOVE = 600
#: entries (frequencies x modes) of one block of the modal loop response's resolvent:
#: small enough to stay in cache (2-2.5x faster per entry at 10^3-10^4 modes than 1 << 20)
RESOLVENT_BLOCK = 1 << 15


class Kernel:
    """Closed-loop algebra of one loop (continuous or sampled); see the module docstring."""

    def __init__(self, P_disp: StateSpace, signals, sensor_signal: str, fixed, variable,
                 sample_time=None, delay=0, discretisation="tustin"):
        self.P_disp = P_disp
        self.signals = tuple(signals)
        C, D = signal_rows(P_disp, self.signals)
        Cs, Ds = signal_rows(P_disp, (sensor_signal,))
        self.B, self.C, self.D = P_disp.B, C, D
        self.n_states = P_disp.n_states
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
        disc = tustin if discretisation == "tustin" else zoh_system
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
    def A(self) -> np.ndarray:
        """The plant's state matrix (formed on first read for a modal plant: the dense
        paths only; the modal ones use omega, zeta and the rows of B and C)."""
        return self.P_disp.A

    @property
    def is_discrete(self) -> bool:
        return self.Ts is not None

    # ------------------------------------------------------------ state space
    def controller(self, g: float):
        return parallel(self.fixed, self.variable, g)

    def closed_loop(self, g: float):
        """The :class:`~.closed_loop.ClosedLoop` at gain g (extra output: the sensor signal)."""
        plant = (self.Ad, self.Bd, self.C, self.D) if self.is_discrete else \
            (self.A, self.B, self.C, self.D)
        return assemble_closed_loop(plant, self.controller(g), sample_time=self.Ts,
                                    delay_samples=self.delay if self.is_discrete else 0,
                                    extra_outputs=(self.Cs, self.Ds))

    def state_matrix(self, g: float) -> np.ndarray:
        """The closed-loop state matrix at gain g (of :meth:`closed_loop`)."""
        plant = (self.Ad, self.Bd, self.C, self.D) if self.is_discrete else \
            (self.A, self.B, self.C, self.D)
        return closed_loop_state_matrix(plant, self.controller(g), sample_time=self.Ts,
                                        delay_samples=self.delay if self.is_discrete else 0)

    def system(self, g: float):
        """(A, B, C, D) of the closed loop at gain g (input w, output the sensor signal)."""
        return self.closed_loop(g).select(("w",), ("z",))

    def poles(self, g: float) -> np.ndarray:
        """All closed-loop eigenvalues at gain g (the last few are cached)."""
        g = float(g)
        cache = self.__dict__.setdefault("_poles_cache", {})
        if g not in cache:
            if len(cache) >= 8:
                cache.pop(next(iter(cache)))
            lam = self._secular_poles(g)
            if lam is None:
                A = check_finite_state_matrix(self.state_matrix(g), g)
                lam = sla.eigvals(A, check_finite=False)
            lam.flags.writeable = False
            cache[g] = lam
        return cache[g]

    def _secular_poles(self, g: float):
        """The certified roots of the secular equation (:mod:`.secular`) for a continuous
        modal loop of at least :data:`SECULAR_POLES_ABOVE` states, else None."""
        if self.is_discrete or not self.modal or self.n_states < SECULAR_POLES_ABOVE:
            return None
        from .secular import secular_problem

        sec = secular_problem(self)[0]
        out = None if sec is None else sec.poles(g)
        if out is None:
            return None
        lam = sec.roots(*out)
        return lam if self.n_states == 2 * sec.m else None

    @property
    def integrators(self) -> int:
        """The controller's pure integrators (poles at s = 0, z = 1 sampled) of its fixed
        and scanned parts (:func:`beamavc.lti.stability.integrator_count`; IFF g/s: one)."""
        if "_integrators" not in self.__dict__:
            self.__dict__["_integrators"] = sum(
                stability.integrator_count(sys.A, getattr(sys, "dt", None))
                for sys in (self.fixed, self.variable) if hasattr(sys, "A"))
        return self.__dict__["_integrators"]

    def deciding_poles(self, g: float) -> np.ndarray:
        """The closed-loop poles at g that decide stability.

        All of them, except, in a continuous loop whose controller has
        ``n = integrators`` pure integrators, the n poles nearest s = 0 when
        each lies within its rounding radius ``kappa_i n_s eps ||A_cl||_F``
        (``kappa_i = 1 / |y_i^H x_i|``, its eigenvalue condition number; the
        first-order perturbation bound, Wilkinson): a plant zero at s = 0
        (G(0) = 0, e.g. a patch beyond the actuator on a cantilever) cancels
        the integrator and the closed loop keeps a pole at s = 0 for every
        gain, which the computation puts at +-1e-11 with the sign of the
        rounding. That pole is marginal, neither stable nor unstable: it is set
        aside (every consumer of the poles that decides stability, the
        growth measure included, sees the same set). A sampled loop's z = 1
        is kept.
        """
        lam = self.poles(g)
        n_int = self.integrators
        if n_int == 0 or self.is_discrete or lam.size <= n_int:
            return lam
        g = float(g)
        cache = self.__dict__.setdefault("_deciding_cache", {})
        if g not in cache:
            if len(cache) >= 8:
                cache.pop(next(iter(cache)))
            near = np.argsort(np.abs(lam))[:n_int]
            out = lam
            if self._within_rounding(g, lam[near]):
                out = np.delete(lam, near)
                out.flags.writeable = False
            cache[g] = out
        return cache[g]

    def _within_rounding(self, g: float, targets: np.ndarray) -> bool:
        """Each of ``targets`` (eigenvalues of A_cl(g)) within its rounding radius of 0."""
        A = np.asarray(self.state_matrix(g))
        lam, left, right = sla.eig(A, left=True, right=True, check_finite=False)
        idx = [int(np.argmin(np.abs(lam - t))) for t in targets]
        cos = np.abs(np.einsum("ij,ij->j", left[:, idx].conj(), right[:, idx]))
        cos /= np.linalg.norm(left[:, idx], axis=0) * np.linalg.norm(right[:, idx], axis=0)
        radius = A.shape[0] * np.finfo(float).eps * np.linalg.norm(A) / np.maximum(cos, 1e-300)
        return bool(np.all(np.abs(lam[idx]) <= radius))

    def growth(self, g: float) -> float:
        """Stability measure :func:`beamavc.lti.stability.boundary_distance` of the poles at g
        that decide stability (:meth:`deciding_poles`): max Re(s) [1/s] (continuous) or
        max |z| - 1 (discrete)."""
        return stability.boundary_distance(self.deciding_poles(g), self.Ts)

    def growth_tolerance(self, g: float = 0.0) -> float:
        """Absolute tolerance below which ``growth`` counts as zero (marginal)."""
        return stability.growth_tolerance(self.poles(g) if self.n_states else (), self.Ts)

    def is_stable(self, poles, margin: float = stability.LOOP_MARGIN) -> bool:
        """Every pole strictly inside the stability region (relative ``margin``)."""
        if self.is_discrete:
            margin = max(margin, stability.LOOP_MARGIN)
        return stability.is_stable(poles, self.Ts, margin)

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
        if denom == 0:   # det(A_cl - sigma I) = det(A - sigma I) (1 + f^T (A - sigma I)^-1 b):
            return complex(sigma)        # sigma is the eigenvalue (e.g. j omega_c at g_c)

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
        step = max(1, RESOLVENT_BLOCK // max(m, 1))
        if x.size > step:                  # blocks of frequencies: O(modes) memory each
            parts = [self.plant_response(x[i:i + step], with_scale)
                     for i in range(0, x.size, step)]
            if not with_scale:
                return np.concatenate(parts)
            return (np.concatenate([p[0] for p in parts]),
                    np.concatenate([p[1] for p in parts]))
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
        fast = self._static_modal_terms()
        if fast is not None:
            return self._static_modal_response(x, fast, with_floor)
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

    def _static_modal_terms(self):
        """The modal sum of L0 for a continuous modal plant with static controller parts
        (velocity feedback, PD, ...), or None. Computed once per kernel (a pure function
        of its matrices): per mode the numerator coefficients of ``K_v P`` (and ``K_f P``)
        on q and q' as the columns of one complex matrix, and the magnitudes of the
        plant's output rows (the rounding floor)."""
        cache = self.__dict__
        if "_static_terms" not in cache:
            terms = None
            if not self.is_discrete and self.modal and self.variable.n_states == 0 \
                    and (self.fixed is None or self.fixed.n_states == 0):
                m = self.omega.size
                Cq, Cv = self.C[:, :m], self.C[:, m:]
                d0 = self.D[:, 0]
                kv = np.asarray(self.variable.D, dtype=float)[0]          # (ny,)
                cols, d = [self.b * (kv @ Cq), self.b * (kv @ Cv)], [float(kv @ d0)]
                if self.fixed is not None:
                    kf = np.asarray(self.fixed.D, dtype=float)[0]
                    cols += [self.b * (kf @ Cq), self.b * (kf @ Cv)]
                    d.append(float(kf @ d0))
                terms = {"w2": self.omega ** 2, "c1": 2.0 * self.zeta * self.omega,
                         "Qr": np.ascontiguousarray(np.column_stack(cols), dtype=float),
                         "d": d,
                         "A": np.column_stack([np.abs(self.b) * np.abs(Cq).sum(axis=0),
                                               np.abs(self.b) * np.abs(Cv).sum(axis=0)]),
                         "ad": float(np.sum(np.abs(self.D))),
                         "kmax": float(np.max(np.abs(kv))) if kv.size else 0.0}
            cache["_static_terms"] = terms
        return cache["_static_terms"]

    @staticmethod
    def _static_modal_response(x, t, with_floor):
        """L0 (and its floor) of :meth:`loop_response` from :meth:`_static_modal_terms`:
        the same modal sum, O(modes) per frequency: one (F, m) resolvent and one product
        with the coefficient columns, in blocks of frequencies of at most
        :data:`RESOLVENT_BLOCK` entries (O(modes) memory per frequency, not F x m)."""
        m = max(t["w2"].size, 1)
        step = max(1, RESOLVENT_BLOCK // m)
        if x.size > step:
            parts = [Kernel._static_modal_response(x[i:i + step], t, with_floor)
                     for i in range(0, x.size, step)]
            if not with_floor:
                return np.concatenate(parts)
            return (np.concatenate([p[0] for p in parts]),
                    np.concatenate([p[1] for p in parts]))
        xx = x[:, None]
        # 1 / (a + j b) = (a - j b) / (a^2 + b^2) in real arithmetic (a = w^2 - x^2,
        # b = 2 zeta w x; no cancellation: a^2 + b^2 is a sum of squares)
        a = t["w2"] - xx * xx                                             # (F, m)
        b = t["c1"] * xx
        d = a * a
        d += b * b
        np.reciprocal(d, out=d)
        a *= d
        b *= d
        Q = t["Qr"]
        R = a @ Q - 1j * (b @ Q)                                          # (F, 2 or 4)
        s = 1j * x
        num = R[:, 0] + s * R[:, 1] + t["d"][0]
        if len(t["d"]) > 1:
            den = 1.0 + (R[:, 2] + s * R[:, 3] + t["d"][1])
            num = num / den
        if not with_floor:
            return num
        S = np.sqrt(d, out=d) @ t["A"]                      # |1 / (a + j b)|, (F, 2)
        floor = 1e-13 * t["kmax"] * (S[:, 0] + np.abs(x) * S[:, 1] + t["ad"])
        if len(t["d"]) > 1:
            floor = floor / np.abs(den)
        return num, floor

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
                    lam = stability.z_to_s(lam, self.Ts)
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

    def gain_scale(self) -> float:
        """1 / (typical |L0| between resonances): the gain at which things happen."""
        c, _ = self.resonances()
        c = np.sort(c[np.isfinite(c) & (c > 0)])
        if c.size > 1:
            x = np.sqrt(c[1:] * c[:-1])
        elif c.size == 1:
            x = c * np.array([0.5, 2.0])
        else:
            x = np.array([1.0, 10.0, 100.0])
        x = x[x <= np.pi] if self.is_discrete else x
        if x.size == 0:
            x = np.array([np.pi / 2])
        with np.errstate(all="ignore"):
            L = np.abs(self.loop_response(x))
        L = L[np.isfinite(L) & (L > 0)]
        return 1.0 / float(np.max(L)) if L.size else 1.0
