"""The structured singular value mu of parametric uncertainty on any loop (SISO or MIMO).

The uncertain parameters p_i = mid_i + half_i delta_i, delta_i real in [-1, 1]
(``youngs_modulus``, ``density``, ``alpha``, ``beta``, ``tip_mass``,
``sensor_position``, ``actuator_position``, ``gain``: the box of
:func:`beamavc.control.analysis.certify.parameter_ranges`), enter the closed loop's
descriptor pencil ``s E(delta) - A(delta)`` (state [q, q', x_k], the full
physical model: M, C = alpha M + beta K, K, the actuator columns, the sensor rows
and the controller, every channel of a MIMO loop). The pencil is the certifier's,
:func:`beamavc.control.analysis._parametric.loop_pencil`, which writes each entry as
a polynomial in the parameters by their exact laws; mu takes each parameter's
coefficient from it. Each must enter affinely (a product such as beta * E, both
uncertain, is refused in one line), so
``s E - A = T0(s) + sum_i delta_i U_i S_i(s) V_i^H`` with U_i, V_i the column and
row spaces of (E_i, A_i), and by Sylvester's determinant identity

    det(jw E - A) = det T0(jw) det(I - M(jw) Delta),
    M(jw) = -S(jw) V^H T0(jw)^-1 U,   Delta = diag(delta_i I_{r_i})

(real repeated scalar blocks). The loop is stable for every point of the box iff
the nominal loop is and mu_Delta(M(jw)) < 1 at every w in [0, inf]: the poles
move continuously with delta and can leave the left half-plane only through the
imaginary axis or through infinity; the sweep covers both (its reverse chart at
u = 1/w = 0 is det E(delta) = det E0 det(I - M Delta): E stays nonsingular), and
negative frequencies mirror the positive ones (real matrices, real delta).

Bounds at one frequency (:func:`mu_bounds`):

* upper: min over D = diag(d_i I_{r_i}) > 0 of sigma_max(D M D^-1) (the
  complex-mu D-scaling bound; any D gives a valid bound, the log-convex
  minimum is found by Brent (two blocks) or Nelder-Mead). It does not use that
  the delta_i are real (no G-scaling): near a lightly damped resonance it may be
  far above the real mu;
* lower: rho_R(M Delta) over Delta in the unit box (the vertices, random points
  and chords between them, where an eigenvalue crossing the real axis is
  bisected onto it): a real eigenvalue lambda > 0 of M Delta is a real perturbation
  Delta / lambda that makes I - M Delta singular, so mu >= lambda. For one
  parameter (Delta = +-I) this is the exact real mu, max |lambda| over the real
  eigenvalues of M.

The peak over frequency (:func:`mu_peak`) cannot be missed: the axis is cut into
intervals (w in [0, W], and u = 1/w in [0, 1/W] beyond, where T0 and S are
rescaled by u), and on each interval [c - h, c + h] the bound at the centre (D
optimised there) is raised by a Lipschitz bound of the variation over the
interval. With T0(c + t) = T0(c) + t F, S(c + t) = S(c) + t G, R = T0(c)^-1,
X = F R, P = D V^H, Q = U D^-1 (D commutes with S), the scaled matrix is
D M D^-1 (c + t) = D M D^-1 (c) + t W (I + t X)^-1 Q with W = S P R X - G P R,
so for h ||X|| < 1

    ||D M D^-1 (c + t) - D M D^-1 (c)|| <= h ||W Q|| + h^2 ||W X|| ||Q|| / (1 - h ||X||)

(2-norms from singular values, inflated by 1e-9 for rounding). Intervals whose bound
exceeds the best centre value by more than ``rtol`` are bisected. Since real mu is
discontinuous in frequency (zero except where an eigenvalue of M Delta is real), its
peak is found as a destabilising perturbation instead: along rays delta = k d of the
box (vertices and random directions) the smallest k with a closed-loop pole on the
imaginary axis (dense eigenvalues of the descriptor pencil, bisection), giving sup_w
mu >= 1 / (k ||d||_inf); the point is verified by the eigenvalues of the loop
rebuilt through the public API.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from ._parametric import PARAMETERS, loop_pencil

__all__ = ["MU_PARAMETERS", "MuBounds", "MuPeak", "UncertainPencil", "box_samples",
           "d_scaled_norm", "mu_bounds", "mu_peak", "open_loop", "uncertain_pencil"]

#: the parameters mu varies: those of the loop's parametric pencil
#: (:data:`beamavc.control.analysis._parametric.PARAMETERS`), each entering affinely
MU_PARAMETERS = tuple(PARAMETERS)
_SAFE = 1e-9                  # relative inflation of floating-point norms


# ---------------------------------------------------------------- the LFT
def _descriptor(loop) -> tuple[np.ndarray, np.ndarray]:
    """(E, A) of the closed loop ``s E - A`` on state [q, q', x_k] (node channels)."""
    return loop_pencil(loop, {}).matrices({})


def open_loop(loop):
    """(E, A, B, C) with the loop transfer ``L(s) = -C (s E - A)^-1 B`` (the return
    ratio at the actuator inputs; :meth:`FeedbackLoop.loop_response` of a node loop)."""
    pencil = loop_pencil(loop, {}, open_loop=True)
    return (*pencil.matrices({}), pencil.inputs, pencil.outputs)


def _loop_at(loop, names, values):
    """The loop rebuilt through the public API at the parameter ``values`` (SI)."""
    from .robust import loop_at

    return loop_at(loop, dict(zip(names, values)))


@dataclass(frozen=True, eq=False)
class UncertainPencil:
    """``s E - A = T0(s) + sum_i delta_i U_i (s Ee_i - Aa_i) V_i^H``, delta_i in [-1, 1].

    Attributes
    ----------
    names : tuple of str
        The uncertain parameters, in the order of the blocks.
    mid, half : ndarray
        p_i = mid_i + half_i delta_i (SI units).
    E0, A0 : ndarray
        The pencil at the centre of the box.
    U, V : ndarray
        Stacked column / row bases (N x r).
    Ee, Aa : ndarray
        Block-diagonal (r x r) parts: S(s) = s Ee - Aa.
    sizes : tuple of int
        r_i, the size of each repeated block.
    B, C : ndarray or None
        Input and output of the open loop (:func:`open_loop`): L = -C (sE - A)^-1 B.
    """

    loop: object
    names: tuple
    mid: np.ndarray
    half: np.ndarray
    E0: np.ndarray
    A0: np.ndarray
    U: np.ndarray
    V: np.ndarray
    Ee: np.ndarray
    Aa: np.ndarray
    sizes: tuple
    B: np.ndarray | None = None
    C: np.ndarray | None = None

    def point(self, delta) -> dict:
        """Parameter values [SI] of the normalised point ``delta``."""
        return {n: float(m + h * d) for n, m, h, d in zip(self.names, self.mid, self.half,
                                                            delta)}

    def matrices(self, delta) -> tuple[np.ndarray, np.ndarray]:
        """(E, A) at ``delta`` from the LFT (E = E0 + U Delta Ee V^H, likewise A)."""
        d = np.repeat(np.asarray(delta, dtype=float), self.sizes)
        return (self.E0 + (self.U * d) @ self.Ee @ self.V.conj().T,
                self.A0 + (self.U * d) @ self.Aa @ self.V.conj().T)

    def poles(self, delta) -> np.ndarray:
        """Closed-loop poles at ``delta`` (dense generalized eigenvalues) [rad/s]."""
        from scipy.linalg import eigvals

        E, A = self.matrices(delta)
        return eigvals(A, E)

    def chart(self, t: float, reverse: bool):
        """(T0, F, S, G) at t: T0(t) + (t' - t) F and S(t) + (t' - t) G near t (forward:
        t = w; reverse: t = u = 1/w with T0 and S multiplied by u)."""
        if not reverse:
            return (1j * t * self.E0 - self.A0, 1j * self.E0, 1j * t * self.Ee - self.Aa,
                    1j * self.Ee)
        return (1j * self.E0 - t * self.A0, -self.A0, 1j * self.Ee - t * self.Aa, -self.Aa)

    def m_matrix(self, t: float, reverse: bool = False) -> np.ndarray:
        """M = -S V^H T0^-1 U at w = t (reverse: u = t)."""
        T0, _, S, _ = self.chart(t, reverse)
        return -S @ (self.V.conj().T @ np.linalg.solve(T0, self.U))


def uncertain_pencil(loop, ranges, *, open_loop: bool = False) -> UncertainPencil:
    """The LFT of ``loop`` over the box ``ranges`` (see the module docstring).

    Parameters
    ----------
    loop : FeedbackLoop
        SISO or MIMO, continuous, node actuators and sensors, the full model.
    ranges : str or mapping
        The box, as :func:`beamavc.control.analysis.certify.parameter_ranges` takes it
        (``"youngs_modulus=5,alpha=50"``, a study's ``[uncertain]`` table); of
        :data:`MU_PARAMETERS`.
    open_loop : bool
        The open loop (:func:`open_loop`: B and C kept in the result, ``gain``
        refused: it scales L) instead of the closed loop.

    Raises
    ------
    ValueError
        A parameter mu does not vary, two parameters that enter as a product,
        a loop it does not cover.
    """
    from .certify import parameter_ranges

    box = parameter_ranges(loop, ranges)
    names = tuple(box)
    for name in names:
        if name not in MU_PARAMETERS:
            raise ValueError(f"mu: uncertain parameter {name!r} must be one of "
                             f"{', '.join(MU_PARAMETERS)}")
    if open_loop and "gain" in names:
        raise ValueError("the open-loop LFT varies the structure; the gain scales L exactly")
    try:
        pencil = loop_pencil(loop, box, open_loop=open_loop)
    except ValueError as err:
        raise ValueError(f"mu: {err}") from None
    lo = np.array([box[n][0] for n in names])
    hi = np.array([box[n][1] for n in names])
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    # each parameter's variable v = (p - offset) / scale (Pencil.variables): the pencil's
    # terms are monomials in the variables; the certain ones are fixed at their values
    v_mid = np.array([(m - pencil.offsets.get(n, 0.0)) / pencil.variables[n][1]
                      for n, m in zip(names, mid)])
    v_half = np.array([h / pencil.variables[n][1] for n, h in zip(names, half)])
    fixed = {k: v[0] for k, v in pencil.variables.items() if k not in names}
    index = {n: i for i, n in enumerate(names)}

    def split(terms):
        """(T0, [T_i]): the terms at delta = 0 and each delta_i's coefficient."""
        T0, Ti = 0.0, [0.0] * len(names)
        for mono, G in terms.items():
            mine = [v for v in mono if v in index]
            c = math.prod(fixed[v] for v in mono if v not in index)
            if len(mine) > 1:
                a, b = sorted(set(mine), key=index.get)[:2]
                if a == b:
                    raise ValueError(f"mu: {a} enters the loop squared; it must enter "
                                     "affinely")
                raise ValueError(f"mu: {a} and {b} enter the loop as a product (e.g. C = "
                                 "beta K with K proportional to E); make one of them certain")
            if not mine:
                T0 = T0 + c * G
                continue
            i = index[mine[0]]
            T0 = T0 + c * v_mid[i] * G
            Ti[i] = Ti[i] + c * v_half[i] * G
        return np.asarray(T0, dtype=float), Ti

    E0, Ei = split(pencil.e_terms)
    A0, Ai = split(pencil.a_terms)
    Nst = pencil.n_states
    E0 = E0 if E0.ndim == 2 else np.zeros((Nst, Nst))
    parts = [(np.asarray(e if np.ndim(e) == 2 else np.zeros((Nst, Nst)), dtype=float),
              np.asarray(a if np.ndim(a) == 2 else np.zeros((Nst, Nst)), dtype=float))
             for e, a in zip(Ei, Ai)]
    io = {"B": pencil.inputs, "C": pencil.outputs}
    Us, Vs, Es, As, sizes = [], [], [], [], []
    for Ei, Ai in parts:
        u, s, _ = np.linalg.svd(np.hstack([Ei, Ai]))
        r = int(np.sum(s > 1e-12 * max(s.max(initial=0), 1e-300)))
        _, s2, vh = np.linalg.svd(np.vstack([Ei, Ai]))
        r = max(r, int(np.sum(s2 > 1e-12 * max(s2.max(initial=0), 1e-300))))
        Ui, Vi = u[:, :r], vh[:r].conj().T          # column / row spaces of (E_i, A_i)
        Us.append(Ui)
        Vs.append(Vi)
        Es.append(Ui.conj().T @ Ei @ Vi)
        As.append(Ui.conj().T @ Ai @ Vi)
        sizes.append(r)
    from scipy.linalg import block_diag

    return UncertainPencil(loop, names, mid, half, E0, A0, np.hstack(Us), np.hstack(Vs),
                           block_diag(*Es), block_diag(*As), tuple(sizes), io.get("B"),
                           io.get("C"))


# ---------------------------------------------------------------- one frequency
def d_scaled_norm(Mx: np.ndarray, sizes, x0=None) -> tuple[float, np.ndarray]:
    """min over D = diag(d_i I) of sigma_max(D M D^-1): (value, log d)."""
    from scipy.optimize import minimize

    k = len(sizes)
    rep = np.repeat(np.arange(k), sizes)

    def f(x):
        d = np.exp(np.concatenate([[0.0], x])[rep])
        return float(np.linalg.norm((d[:, None] * Mx) / d[None, :], 2))

    if k == 1:
        return f(np.zeros(0)), np.zeros(1)
    x = np.zeros(k - 1) if x0 is None else np.asarray(x0[1:], dtype=float)
    best = f(x)
    if k == 2:                              # one ratio: Brent's method
        from scipy.optimize import minimize_scalar

        r = minimize_scalar(lambda y: f(np.array([y])), bracket=(x[0] - 0.5, x[0] + 0.5),
                            options={"xtol": 1e-7})
        if r.fun < best:
            x, best = np.array([r.x]), float(r.fun)
        return best, np.concatenate([[0.0], x])
    res = minimize(lambda y: math.log(max(f(y), 1e-300)), x, method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 400 * k})
    if res.fun < math.log(max(best, 1e-300)):
        x, best = res.x, f(res.x)
    return best, np.concatenate([[0.0], x])


def box_samples(k: int, n: int = 64, seed: int = 0) -> np.ndarray:
    """Points of the unit box [-1, 1]^k: every vertex (k <= 8) and random points."""
    rng = np.random.default_rng(seed)
    if k <= 8:
        verts = np.array(np.meshgrid(*[[-1.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
    else:
        verts = rng.choice([-1.0, 1.0], size=(256, k))
    return np.vstack([verts, rng.uniform(-1, 1, size=(n, k))])


def _real_lambda(Mx, sizes, d) -> float:
    """The largest real positive eigenvalue of M Delta(d) (0 if none) / ||d||_inf."""
    lam = np.linalg.eigvals(Mx * np.repeat(d, sizes)[None, :])
    tol = 1e-9 * max(1.0, float(np.abs(lam).max(initial=0)))
    real = lam.real[(np.abs(lam.imag) <= tol) & (lam.real > 0)]
    return float(real.max()) / max(float(np.abs(d).max()), 1e-300) if real.size else 0.0


def _chord(Mx, sizes, a, b, n: int = 24) -> float:
    """Real eigenvalues of M Delta along the chord from a to b of the box: an eigenvalue
    whose imaginary part changes sign (Re > 0) is bisected to the real axis (a
    codimension-one event that a chord meets generically, unlike random points)."""
    from scipy.optimize import linear_sum_assignment

    def eig(t):
        d = a + t * (b - a)
        return np.linalg.eigvals(Mx * np.repeat(d, sizes)[None, :]), d

    best = 0.0
    t0, (l0, _) = 0.0, eig(0.0)
    for t1 in np.linspace(0, 1, n + 1)[1:]:
        l1, _ = eig(t1)
        r, c = linear_sum_assignment(np.abs(l0[:, None] - l1[None, :]))
        for i, j in zip(r, c):
            p, q = l0[i], l1[j]
            if p.imag * q.imag < 0 and p.real > 0 and q.real > 0:
                lo, hi, lam = t0, t1, p
                for _ in range(60):
                    mid = (lo + hi) / 2
                    lm, _ = eig(mid)
                    v = lm[np.argmin(np.abs(lm - lam))]
                    lo, hi, lam = (mid, hi, v) if v.imag * p.imag > 0 else (lo, mid, lam)
                    if hi - lo < 1e-15:
                        break
                best = max(best, _real_lambda(Mx, sizes, a + lo * (b - a)),
                           _real_lambda(Mx, sizes, a + hi * (b - a)))
        t0, l0 = t1, l1
    return best


def _lower(Mx: np.ndarray, sizes, samples) -> float:
    """A real-mu lower bound: the largest real positive eigenvalue lambda of M Delta
    (over ||Delta||_inf) at the sampled points and along chords between them (each is
    a real perturbation Delta / lambda making I - M Delta singular)."""
    best = max((_real_lambda(Mx, sizes, d) for d in samples), default=0.0)
    if len(sizes) > 1:
        for a, b in zip(samples[:-1], samples[1:]):
            best = max(best, _chord(Mx, sizes, a, b))
    return best


@dataclass(frozen=True)
class MuBounds:
    """mu bounds at each frequency: ``lower <= mu <= upper`` (see :func:`mu_bounds`)."""

    frequency_hz: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    names: tuple

    def to_dict(self) -> dict:
        return {"frequency_hz": self.frequency_hz.tolist(), "mu_upper": self.upper.tolist(),
                "mu_lower": self.lower.tolist(), "parameters": list(self.names)}


def mu_bounds(loop, ranges, frequency_hz, *, samples: int = 64, seed: int = 0,
              lower: bool = True) -> MuBounds:
    """Upper and lower bounds of mu at the frequencies ``frequency_hz`` [Hz].

    Parameters
    ----------
    loop : FeedbackLoop
    ranges : str or mapping
        The box (see :func:`uncertain_pencil`).
    frequency_hz : array_like
        Frequencies [Hz] (>= 0).
    samples, seed : int
        Random points of the box for the lower bound (besides the vertices).
    lower : bool
        Compute the lower bound (False: the upper bound alone, lower = 0).

    Returns
    -------
    MuBounds
    """
    from ..._validation import check_int

    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ValueError("frequency_hz must be finite frequencies >= 0 Hz")
    lp = ranges if isinstance(ranges, UncertainPencil) else uncertain_pencil(loop, ranges)
    pts = box_samples(len(lp.names), check_int("samples", samples, 0), seed)
    up, low = np.empty(f.size), np.empty(f.size)
    x = None
    for i, fi in enumerate(f):
        Mx = lp.m_matrix(2 * math.pi * fi)
        up[i], x = d_scaled_norm(Mx, lp.sizes, x)
        low[i] = min(_lower(Mx, lp.sizes, pts), up[i]) if lower else 0.0
    return MuBounds(f, up, low, lp.names)


# ---------------------------------------------------------------- the peak
def _interval_bound(lp: UncertainPencil, c: float, h: float, reverse: bool, x0):
    """(bound over [c - h, c + h], value at c, log d at c); inf when h ||F R|| >= 1."""
    T0, F, S, G = lp.chart(c, reverse)
    R = np.linalg.inv(T0)
    value, x = d_scaled_norm(-S @ (lp.V.conj().T @ R @ lp.U), lp.sizes, x0)
    if h == 0:
        return value, value, x
    d = np.exp(x[np.repeat(np.arange(len(lp.sizes)), lp.sizes)])
    P = d[:, None] * lp.V.conj().T
    Q = lp.U / d[None, :]
    X = F @ R
    q = h * np.linalg.norm(X, 2) * (1 + _SAFE)
    if q >= 1:
        return math.inf, value, x
    PR = P @ R
    W = S @ PR @ X - G @ PR                       # M(c + t) - M(c) = t W (I + t X)^-1 Q
    bound = value + h * (np.linalg.norm(W @ Q, 2)
                         + h * np.linalg.norm(W @ X, 2) * np.linalg.norm(Q, 2) / (1 - q))
    return bound * (1 + _SAFE) + 1e-300, value, x


@dataclass(frozen=True)
class MuPeak:
    """The peak of mu over frequency (see :func:`mu_peak`).

    Attributes
    ----------
    verdict : str
        'certified_stable' (upper < 1: stable over the whole box), 'unstable'
        (a destabilising point inside the box, verified) or 'undecided'.
    upper : float
        >= sup over w of the D-scaled upper bound, so >= sup_w mu.
    upper_frequency_hz : float
        Where the largest centre value of the upper bound was found.
    lower : float
        <= sup_w mu: the largest of 1 / (k ||d||_inf) of the destabilising
        perturbation found and the per-frequency lower bounds at w = 0 and at
        the upper bound's peak.
    destabilising : dict or None
        Its parameter values [SI], pole [rad/s] (``pole_real``, ``pole_imag``),
        frequency [Hz], scale ``k`` (the point is k d, d in the unit box) and
        ``verified`` (the loop rebuilt through the public API has a pole in the
        right half-plane at 1.001 k; False also when that point is unphysical,
        e.g. a negative damping coefficient outside the box: the lower bound
        holds for the LFT all the same).
    intervals : int
        Frequency intervals checked.
    """

    verdict: str
    upper: float
    upper_frequency_hz: float
    lower: float
    destabilising: dict | None
    intervals: int
    names: tuple = field(default=())

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "mu_upper": self.upper,
                "mu_upper_frequency_hz": self.upper_frequency_hz, "mu_lower": self.lower,
                "destabilising": self.destabilising, "intervals_checked": self.intervals,
                "parameters": list(self.names)}


def _crossing(lp: UncertainPencil, d: np.ndarray, k_max: float, n_scan: int = 24):
    """Smallest k in (0, k_max] with a pole of the pencil at k d in Re >= 0 (scan +
    bisection), or None."""
    def unstable(k):
        return float(np.max(lp.poles(k * d).real)) >= 0

    ks = np.linspace(0, k_max, n_scan + 1)[1:]
    prev = 0.0
    for k in ks:
        if unstable(k):
            a, b = prev, k
            for _ in range(50):
                mid = (a + b) / 2
                a, b = (a, mid) if unstable(mid) else (mid, b)
                if b - a <= 1e-10 * b:
                    break
            return b
        prev = k
    return None


def _destabilising(lp: UncertainPencil, k_max: float, n_dirs: int, seed: int):
    """The destabilising perturbation of smallest ||delta||_inf found along rays."""
    best = None
    for d in box_samples(len(lp.names), n_dirs, seed):
        d = d / np.abs(d).max()
        kmax = k_max if best is None else min(k_max, best[0])
        k = _crossing(lp, d, kmax)
        if k is not None and (best is None or k < best[0]):
            best = (k, d)
    if best is None:
        return None
    k, d = best
    lam = lp.poles(k * d)
    pole = complex(lam[np.argmax(lam.real)])
    pt = lp.point(1.001 * k * d)
    try:                          # outside the box (k > 1) a value may be unphysical
        rebuilt = _loop_at(lp.loop, lp.names, list(pt.values()))
        grow = float(np.max(rebuilt.poles().real))
    except ValueError:
        grow = math.nan
    return {"k": float(k), "parameters": lp.point(k * d), "pole_real": pole.real,
            "pole_imag": abs(pole.imag), "frequency_hz": abs(pole.imag) / (2 * math.pi),
            "verified": bool(grow > 0),
            "max_real_pole_above": None if math.isnan(grow) else grow}


def mu_peak(loop, ranges, *, fmax: float | None = None, rtol: float = 0.01,
            max_intervals: int = 20_000, directions: int = 16, k_max: float = 4.0,
            seed: int = 0) -> MuPeak:
    """The peak over frequency of mu, bounded above by a sweep that cannot miss it.

    Parameters
    ----------
    loop : FeedbackLoop
        SISO or MIMO (see :func:`uncertain_pencil`); the nominal loop must be stable.
    ranges : str or mapping
        The box.
    fmax : float, optional
        Frequency [Hz] where the forward chart hands over to u = 1/w (default: 4 x
        the largest closed-loop pole frequency); the sweep covers [0, inf] either way.
    rtol : float
        The bound may exceed the best centre value by this fraction.
    max_intervals : int
        Budget; beyond it the upper bound is the largest open interval's bound.
    directions, seed : int
        Random rays of the box for the destabilising perturbation (besides vertices).
    k_max : float
        The rays are searched out to k_max times the box (a destabilising point at
        k > 1 lies outside the box: mu lower bound 1/k < 1).

    Returns
    -------
    MuPeak
    """
    from ..._validation import check_int, check_positive

    rtol = check_positive("rtol", rtol)
    k_max = check_positive("k_max", k_max)
    budget = check_int("max_intervals", max_intervals, 1)
    lp = ranges if isinstance(ranges, UncertainPencil) else uncertain_pencil(loop, ranges)
    nominal = lp.poles(np.zeros(len(lp.names)))
    if not np.all(nominal.real < 0):
        raise ValueError("mu: the nominal loop (the centre of the box) is unstable; mu "
                         "bounds robust stability of a stable nominal loop")
    W = 2 * math.pi * (check_positive("fmax", fmax) if fmax is not None else
                       4 * float(np.abs(nominal.imag).max(initial=1.0)) / (2 * math.pi)
                       + 1.0)
    heap: list = []
    best, best_at, count = 0.0, 0.0, 0
    for reverse, width in ((False, W), (True, 1 / W)):
        b, v, x = _interval_bound(lp, width / 2, width / 2, reverse, None)
        count += 1
        heapq.heappush(heap, (-b, width / 2, width / 2, reverse, tuple(x)))
        if v > best:
            best, best_at = v, (width / 2 if not reverse else 2 / width)
    while heap and count < budget:
        negb, c, h, reverse, x = heap[0]
        if -negb <= best * (1 + rtol) + 1e-12:
            break
        heapq.heappop(heap)
        for cc in (c - h / 2, c + h / 2):
            b, v, xx = _interval_bound(lp, cc, h / 2, reverse, np.array(x))
            count += 1
            if v > best:
                best, best_at = v, (cc if not reverse else (1 / cc if cc > 0 else math.inf))
            heapq.heappush(heap, (-b, cc, h / 2, reverse, tuple(xx)))
    open_bound = -heap[0][0] if heap else 0.0
    upper = open_bound if open_bound > best * (1 + rtol) else best * (1 + rtol) + 1e-12
    dest = _destabilising(lp, k_max, check_int("directions", directions, 0), seed)
    pts = box_samples(len(lp.names), 16, seed)      # per-frequency bounds are lower ones too
    lower = max(_lower(lp.m_matrix(0.0), lp.sizes, pts),
                _lower(lp.m_matrix(2 * math.pi * best_at), lp.sizes, pts)
                if math.isfinite(best_at) else 0.0,
                0.0 if dest is None else 1.0 / dest["k"])
    if dest is not None and dest["k"] <= 1 and dest["verified"]:
        verdict = "unstable"
    elif upper < 1:
        verdict = "certified_stable"
    else:
        verdict = "undecided"
    return MuPeak(verdict, float(upper), float(best_at / (2 * math.pi)), float(lower), dest,
                  count, lp.names)

