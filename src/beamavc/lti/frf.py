"""Receptance and transfer functions of the beam (eq. 17, 19 and 24).

The receptance H_rq(j omega) relates a harmonic force F_q exp(j omega t) on
node q to the displacement Y_r of node r (convention exp(+j omega t), as in
the paper). Two independent evaluations:

* ``method='modal'`` (default), modal superposition with the damped modal
  form of eq. 24::

      H_rq(j omega) = sum_n k_n / (omega_n^2 + 2 j zeta_n omega_n omega - omega^2),
      k_n = v_{r,n} v_{q,n}

  (mass-normalised shapes, eq. 18). Optionally truncated to the lowest m
  modes, with the static residual ``K^-1 - sum_{n<=m} v_n v_n^T / omega_n^2``
  added back (exact K^-1 from ``model.static_deflection``).
* ``method='direct'``: a solve of the dynamic stiffness
  ``(K + j omega C - omega^2 M) Y = F`` per frequency (eq. 16-17), no modes.
  The uniform lumped beam (:class:`~beamavc.LumpedBeam` with Rayleigh damping,
  from 1000 elements on) takes the chain solve of
  :func:`beamavc._banded.lumped_chain_solve`: every interior row is the same
  recurrence, solved as a transfer matrix in backward differences whose
  static part is exact integer arithmetic and whose powers come from
  repeated squaring, O(log N) per frequency (1,000 frequencies at
  N = 100,000 in ~0.1 s). Every quantity that would cancel (the free-end
  determinant, the minors of a clamp solution with a load's) is read from the
  second compound of the transfer matrix, so its relative error is ~eps times
  the resonance amplification: <= 9e-15 for H_{N,1} and interior pairs from
  1 Hz to 1.2 MHz at N = 1000..100,000, against a longdouble refinement in
  curvature coordinates and a 260-digit transfer-matrix solve. It takes
  frequencies up to kappa L = 500 (1.2003 MHz at N = 1000, 1.1994 MHz at
  N = 100,000 for the paper's beam; kappa the evanescent wavenumber); the
  frequencies past it take the banded solve below and are flagged in
  :attr:`FrequencyResponse.fallback`, with an error estimate
  (:attr:`FrequencyResponse.fallback_error`, eps N^2 times the response at the
  force): a far transfer there (H_{N,1} at 1.2 MHz, N = 100,000: 4.4e-39 m/N)
  is below the estimate (1e-26) and comes out as round-off. Everything else
  (FE and matrix models, higher frequencies, many nodes) takes the banded
  solve of :meth:`beamavc.lti.second_order.SecondOrderSystem.frequency_response`
  (banded LU with extended-precision refinement, or the complex-symmetric
  LDL^T across all frequencies); for the lumped beam that elimination carries
  the deviation from the exact factorisation of its integer stiffness
  pattern, and what is left grows like eps N^2 times the resonance
  amplification: at N = 100,000 (H_{N,1}) 2e-6 at 1 Hz and 3.6e-2 next to
  the second resonance against the references. The modal sum with 60 modes
  and the static residual is accurate to ~1e-8 at low frequency there and
  loses accuracy towards the top of the range (2.6e-3 at 2 kHz for a force
  next to the clamp), where it has not converged. Modal damping gives a dense
  C: that case takes the dense LU (memory-checked); use the modal sum there.

Velocity and acceleration responses are ``(j omega)^k`` times the receptance
(k = 1, 2; section 3.1): mobility and accelerance.

Notes
-----
Eq. 24 as printed, ``omega_n^2 + 2 zeta_n omega_n - omega^2``, lacks the
factor ``j omega`` of the damping term (it is not even dimensionally
consistent); the modal equation ``q'' + 2 zeta omega_n q' + omega_n^2 q = f``
gives the form used here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import defaults as D
from .._arrays import readonly
from .._blas import small_problem
from .._display import ResultTable, displayed
from .._validation import check_choice, check_finite, check_int, check_nodes, check_positive
from ..models.modal import modes_with_rows, takes_rows
from ..models.protocol import check_model
from .statespace import QUANTITIES, quantity_order

__all__ = [
    "METHODS",
    "UNITS",
    "FrequencyResponse",
    "frequency_grid",
    "frequency_response",
    "receptance_matrix",
]

METHODS = ("modal", "direct")
#: modes kept for the metadata of a direct response of a large model
DIRECT_METADATA_MODES = 32
#: above this many DOFs the full modal sum is checked against the machine's memory
DENSE_MODES_LIMIT = 4000
#: SI unit of each response quantity per newton of force
UNITS = {"displacement": "m/N", "velocity": "(m/s)/N", "acceleration": "(m/s^2)/N"}


def _frequencyresponse_summary(r) -> list:
    return [
        ("label", r.label or None),
        ("quantity", r.quantity),
        ("actuator", r.actuator),
        ("sensor", r.sensor),
        ("points", len(r.omega)),
        ("fmin_hz", float(r.omega[0] / (2 * np.pi)) if len(r.omega) else None),
        ("fmax_hz", float(r.omega[-1] / (2 * np.pi)) if len(r.omega) else None),
        ("method", r.method),
    ]


def _frequencyresponse_frame(r) -> ResultTable:
    return ResultTable([{"frequency_hz": float(f), "magnitude": float(m), "phase_deg": float(p),
                         "real": float(h.real), "imag": float(h.imag)}
                        for f, m, p, h in zip(r.frequency_hz, r.magnitude, r.phase_deg,
                                              r.response)], title=r.label or "")


@displayed(_frequencyresponse_summary, frame=_frequencyresponse_frame)
@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A SISO frequency response from a force on one node to one sensor.

    Attributes
    ----------
    omega : ndarray, shape (F,)
        Angular frequencies [rad/s].
    response : ndarray, shape (F,), complex
        ``(j omega)^k H_{sensor, actuator}(j omega)`` in SI units per newton:
        [m/N], [(m/s)/N] or [(m/s^2)/N] for k = 0, 1, 2.
    quantity : str
        'displacement', 'velocity' or 'acceleration'.
    actuator, sensor : int or str
        1-based nodes q (force) and r (measurement), or the names of the
        transducers.
    method : str
        'modal' or 'direct' (computed), 'measured' (:meth:`from_measurement`).
    n_modes : int or None
        Number of modes kept by the modal sum (None for 'direct').
    residual : bool
        Whether the static residual of the omitted modes was added.
    natural_frequencies : ndarray
        omega_n of the model's modes [rad/s] (for marking resonances).
    damping_ratios : ndarray
        zeta_n of those modes [-].
    label : str
        Legend text.
    model : dict
        ``model.describe()`` of the model (metadata).
    input, output : Channel or None
        Name, quantity and unit of the input and the output
        (:class:`beamavc.transducers.Channel`).
    fallback : ndarray of bool, shape (F,)
        ``method='direct'``: True at each frequency of a uniform lumped beam
        past the exact chain solve's range (:func:`beamavc._banded.chain_omega_max`,
        kappa L = 500: ~1.2 MHz for the paper's beam), solved instead by the
        banded elimination, whose error grows like eps N^2 (a far transfer
        such as H_{N,1} there can be pure round-off). False elsewhere.
    fallback_error : ndarray, shape (F,)
        Where :attr:`fallback`: the estimated absolute error of the response
        there, ``eps N^2 max(|x_q|, |y|)`` (x_q the response at the force,
        y the output; same unit as :attr:`response`); NaN elsewhere.
    """

    omega: np.ndarray
    response: np.ndarray
    quantity: str
    actuator: int
    sensor: int
    method: str = "modal"
    n_modes: int | None = None
    residual: bool = False
    natural_frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    damping_ratios: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    label: str = ""
    model: dict = field(default_factory=dict, repr=False)
    input: object = field(default=None, repr=False)
    output: object = field(default=None, repr=False)
    fallback: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False)
    fallback_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega", readonly(self.omega))
        object.__setattr__(self, "response", readonly(self.response, dtype=complex))
        F = np.shape(self.omega)[0] if np.ndim(self.omega) else 1
        flags = np.asarray(self.fallback, dtype=bool)
        object.__setattr__(self, "fallback", readonly(flags if flags.size else
                                                      np.zeros(F, dtype=bool), dtype=bool))
        err = np.asarray(self.fallback_error, dtype=float)
        object.__setattr__(self, "fallback_error",
                           readonly(err if err.size else np.full(F, np.nan)))
        object.__setattr__(self, "natural_frequencies",
                           readonly(self.natural_frequencies))
        object.__setattr__(self, "damping_ratios",
                           readonly(self.damping_ratios))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Frequencies f = omega / (2 pi) [Hz]."""
        return self.omega / (2.0 * math.pi)

    @property
    def magnitude(self) -> np.ndarray:
        """|response| in SI units of the quantity per newton (see :attr:`unit`)."""
        return np.abs(self.response)

    @property
    def magnitude_db(self) -> np.ndarray:
        """20 log10 |response| [dB re 1 SI unit per newton]."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.magnitude)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase [deg], unwrapped along increasing frequency.

        The point of lowest frequency lies in (-180, 180]; the others follow
        continuously (standard for Bode plots).
        """
        order = np.argsort(self.omega, kind="stable")
        ph = np.empty(self.omega.size)
        ph[order] = np.unwrap(np.angle(self.response[order]))
        return np.degrees(ph)

    @property
    def unit(self) -> str:
        """SI unit of :attr:`magnitude`, e.g. '(m/s)/N', 'm/V', 'C/N'."""
        if self.input is None or self.output is None or (
                self.input.unit == "N" and self.output.quantity in UNITS):
            return UNITS[self.quantity]
        return f"{_group(self.output.unit)}/{_group(self.input.unit)}"

    @property
    def axis_label(self) -> tuple[str, str]:
        """(what, unit) for the magnitude axis: e.g. ('charge/voltage', 'C/V')."""
        if self.input is None or self.output is None:
            return self.quantity, self.unit
        return f"{self.output.quantity}/{self.input.quantity}", self.unit

    @property
    def natural_frequencies_hz(self) -> np.ndarray:
        """f_n [Hz] of the model's modes."""
        return self.natural_frequencies / (2.0 * math.pi)

    def peaks(self) -> list[tuple[float, float]]:
        """Local maxima of the magnitude: ``[(frequency [Hz], magnitude [SI/N]), ...]``.

        Interior points of the (sorted) grid larger than both neighbours.
        """
        order = np.argsort(self.omega, kind="stable")
        f, m = self.frequency_hz[order], self.magnitude[order]
        idx = np.flatnonzero((m[1:-1] > m[:-2]) & (m[1:-1] >= m[2:])) + 1
        return [(float(f[i]), float(m[i])) for i in idx]

    def to_dict(self) -> dict:
        """Plain data for JSON output (lists of floats)."""
        return {
            "frequency_hz": self.frequency_hz.tolist(),
            "magnitude": self.magnitude.tolist(),
            "phase_deg": self.phase_deg.tolist(),
            "real": self.response.real.tolist(),
            "imag": self.response.imag.tolist(),
            "unit": self.unit,
            "actuator": self.actuator,
            "sensor": self.sensor,
            "input": None if self.input is None else self.input.as_dict(),
            "output": None if self.output is None else self.output.as_dict(),
            "quantity": self.quantity,
            "method": self.method,
            "n_modes": self.n_modes,
            "residual": self.residual,
            "natural_frequencies_hz": self.natural_frequencies_hz.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "fallback": self.fallback.tolist(),
            "fallback_error": [None if not f else float(e)
                               for f, e in zip(self.fallback, self.fallback_error)],
        }

    @classmethod
    def from_measurement(cls, frequency_hz, response, quantity: str, *, reference_node: int,
                         response_node: int, label: str = "",
                         metadata: dict | None = None) -> FrequencyResponse:
        """A measured FRF (e.g. read from a UFF file), validated.

        Parameters
        ----------
        frequency_hz : array_like, shape (F,)
            Strictly increasing frequencies >= 0 [Hz].
        response : array_like, shape (F,), complex
            The FRF in SI units per newton ([m/N], [(m/s)/N] or [(m/s^2)/N]).
        quantity : {'displacement', 'velocity', 'acceleration'}
            Measured quantity.
        reference_node, response_node : int
            Node numbers (>= 1) of the excitation and of the response
            (stored as ``actuator`` and ``sensor``).
        label : str
            Legend text.
        metadata : dict, optional
            Source information (file, dataset, directions), kept in :attr:`model`.
        """
        from .._validation import check_array

        f = check_array("frequency_hz", frequency_hz, "frequencies [Hz]", finite=False).ravel()
        h = check_array("response", response, "complex responses", finite=False,
                        complex_=True).ravel()
        if metadata is not None and not isinstance(metadata, dict):
            raise ValueError(f"metadata must be a dict, got {type(metadata).__name__}")
        if f.size == 0 or h.shape != f.shape:
            raise ValueError(f"response must have one value per frequency ({f.size}), "
                             f"got {h.size}")
        if not np.all(np.isfinite(f)) or f[0] < 0 or np.any(np.diff(f) <= 0):
            raise ValueError("frequency_hz must be finite, >= 0 and strictly increasing")
        bad = ~np.isfinite(h)
        if bad.any():
            raise ValueError(f"response must be finite, got {int(bad.sum())} NaN or infinite "
                             f"value(s) of {h.size}")
        q = QUANTITIES[quantity_order(quantity)]
        ref = check_int("reference_node", reference_node, 1)
        rsp = check_int("response_node", response_node, 1)
        if not isinstance(label, str):
            raise ValueError(f"label must be a string, got {label!r}"[:200])
        return cls(omega=2.0 * math.pi * f, response=h, quantity=q, actuator=ref, sensor=rsp,
                   method="measured", label=label or f"H$_{{{rsp},{ref}}}$ (measured)",
                   model=dict(metadata or {}))

    def plot(self, ax=None, path=None, **kwargs):
        """Bode plot (magnitude in dB and phase); see :func:`beamavc.plots.frf.plot_bode`.

        Nothing is shown: in a script, save the figure (``path``) or call
        ``matplotlib.pyplot.show()``; in Jupyter the returned figure displays itself.

        Parameters
        ----------
        ax : Axes or (Axes, Axes), optional
            Draw on these axes (magnitude only on a single Axes) and return them.
        path : str or path-like, optional
            Also save the figure there (``.png``, ``.svg`` or ``.pdf``).
        **kwargs
            Passed to :func:`~beamavc.plots.frf.plot_bode` (``title``, ``label``...).

        Returns
        -------
        Figure or Axes
            The new matplotlib Figure when ``ax`` is None, else what was drawn on
            (``ax``).
        """
        from ..plots import save_figure
        from ..plots.frf import plot_bode

        drawn = plot_bode(self, ax=ax, **kwargs)
        first = drawn[0] if isinstance(drawn, (tuple, list, np.ndarray)) else drawn
        if path is not None:
            save_figure(first.figure, path)
        return first.figure if ax is None else drawn


def _group(unit: str) -> str:
    """Parenthesise a compound unit for a ratio: 'm/s' -> '(m/s)', 'N m' -> '(N m)'."""
    return f"({unit})" if ("/" in unit or " " in unit) else unit


# ---------------------------------------------------------------- frequency grid
def frequency_grid(omega_min: float, omega_max: float, points: int = 1000, *,
                   model=None, natural_frequencies=None, damping_ratios=None,
                   resonance_share: float = 0.5, min_width: float = 1e-3) -> np.ndarray:
    """Frequencies that resolve every lightly damped resonance [rad/s].

    A log-uniform grid is blended with one Cauchy (Lorentzian) density in
    log-frequency per resonance, centred on ln omega_n with scale zeta_n, the
    relative half-power half-width of the peak. The grid is the inverse of the
    blended cumulative distribution at ``points`` equally spaced levels, so it
    is strictly increasing, includes both ends and puts about a quarter of each
    resonance's share inside its half-power band: peaks are not missed and
    their level is sampled to a fraction of a percent.

    Parameters
    ----------
    omega_min, omega_max : float
        Range [rad/s], 0 < omega_min < omega_max.
    points : int
        Number of frequencies (>= 2).
    model : StructuralModel, optional
        Take the resonances (omega_n, zeta_n) from its modes.
    natural_frequencies : array_like, optional
        omega_n [rad/s] (instead of ``model``).
    damping_ratios : float or array_like, optional
        zeta_n [-] of those resonances; default 0.01.
    resonance_share : float
        Fraction of the points given to the resonances (0..1), default 0.5.
    min_width : float
        Lower bound on the relative width used for a resonance (undamped
        modes) [-].

    Returns
    -------
    ndarray, shape (points,)
        Strictly increasing angular frequencies [rad/s].
    """
    w0 = check_positive("omega_min", omega_min, "rad/s")
    w1 = check_positive("omega_max", omega_max, "rad/s")
    if not w1 > w0:
        raise ValueError(f"omega_max must be > omega_min = {w0:g} rad/s, got {w1:g}")
    from .._memory import check_count
    from ..defaults import MAX_FREQUENCY_HZ

    if w1 > 2 * math.pi * MAX_FREQUENCY_HZ:
        raise ValueError(f"omega_max must be <= 2 pi {MAX_FREQUENCY_HZ:g} Hz "
                         f"({2 * math.pi * MAX_FREQUENCY_HZ:.4g} rad/s), got {w1:g} rad/s")
    points = check_int("points", points, 2)
    # the bisection holds ~8 arrays of `points` (and one per resonance): bounded first
    check_count("points", points, 8.0 * 12, "the frequency grid", "use fewer points")
    share_ = check_finite("resonance_share", resonance_share)
    if not 0.0 <= share_ < 1.0:
        raise ValueError(f"resonance_share must be in [0, 1), got {resonance_share!r}")
    resonance_share = share_
    min_width = check_positive("min_width", min_width)
    if model is not None:
        modes = _resonances(check_model("model", model), w1)
        wn, zn = modes.omega, model.damping_ratios(modes)
    elif natural_frequencies is not None:
        from .._validation import check_array

        wn = np.atleast_1d(check_array("natural_frequencies", natural_frequencies,
                                       "natural frequencies [rad/s]", ndim=(0, 1)))
        zn = check_array("damping_ratios", 0.01 if damping_ratios is None else damping_ratios,
                         "damping ratios", ndim=(0, 1))
        if zn.size not in (1, wn.size):
            raise ValueError(f"damping_ratios must be one ratio or one per natural frequency "
                             f"({wn.size}), got {zn.size}")
        zn = np.broadcast_to(zn, wn.shape)
    else:
        wn = zn = np.zeros(0)
    x0, x1 = math.log(w0), math.log(w1)
    gam = np.clip(np.asarray(zn, dtype=float), min_width, 0.3)
    keep = (wn > 0) & (np.log(np.where(wn > 0, wn, 1.0)) > x0 - 3 * gam) \
        & (np.log(np.where(wn > 0, wn, 1.0)) < x1 + 3 * gam)
    xn, gam = np.log(wn[keep]), gam[keep]
    share = resonance_share if xn.size else 0.0
    lo = np.arctan((x0 - xn) / gam)
    span = np.arctan((x1 - xn) / gam) - lo

    def cdf(x):
        base = (1.0 - share) * (x - x0) / (x1 - x0)
        if not xn.size:
            return base
        res = (np.arctan((x[:, None] - xn) / gam) - lo) / span
        return base + share * res.mean(axis=1)

    u = np.linspace(0.0, 1.0, points)
    a, b = np.full(points, x0), np.full(points, x1)
    for _ in range(64):   # bisection: the CDF is strictly increasing
        mid = 0.5 * (a + b)
        below = cdf(mid) < u
        a, b = np.where(below, mid, a), np.where(below, b, mid)
    x = 0.5 * (a + b)
    x[0], x[-1] = x0, x1
    w = np.exp(x)
    w[0], w[-1] = w0, w1
    return np.maximum.accumulate(w)


def _resonances(model, omega_max: float):
    """The modes up to past ``omega_max`` [rad/s] (sparse search for large N)."""
    N = model.n_dof
    if N <= 400:
        return model.modes()
    count, top = 16, N // 2 - 1
    while True:
        modes = model.modes(min(count, top))
        if modes.omega[-1] > 1.5 * omega_max or count >= top:
            return modes
        count *= 4


# ---------------------------------------------------------------- receptance
def _omega(omega) -> np.ndarray:
    from .._validation import _describe

    if isinstance(omega, (str, bytes)):
        raise ValueError(f"omega must be an array of angular frequencies [rad/s], got "
                         f"{_describe(omega)}")
    try:
        w = np.atleast_1d(np.asarray(omega, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"omega must be an array of angular frequencies [rad/s], got "
                         f"{_describe(omega)}") from None
    if w.size == 0:
        raise ValueError("omega must hold at least one frequency, got none")
    bad = ~np.isfinite(w) | (w < 0)
    if bad.any():
        raise ValueError(f"omega must be finite and >= 0 rad/s, got {w[bad][0]!r}")
    return w


def receptance_matrix(model, omega, actuators=None, sensors=None,
                      quantity: str | int | None = None, method: str = "modal",
                      n_modes: int | None = None, residual: bool = False) -> np.ndarray:
    """Transfer matrix ``(j omega)^k H_rq(j omega)`` for sensor nodes r, actuator nodes q.

    Parameters
    ----------
    model : StructuralModel (LumpedBeam, FEBeam, MatrixModel, ...)
        The structure with its (proportional) damping.
    omega : array_like
        Angular frequencies [rad/s], >= 0.
    actuators, sensors : int, transducer or sequence of them, optional
        1-based nodes q and r (default all nodes 1..N), or transducers of
        :mod:`beamavc.transducers` (patches, point forces and moments at any
        position, strain, motion sensors; see :func:`beamavc.lti.plant.plant`).
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}, optional
        Output quantity (s^k, section 3.1); default the sensors' own, else
        'displacement'.
    method : {'modal', 'direct'}
        Modal superposition (eq. 24) or direct solve of eq. 16-17.
    n_modes : int, optional
        ``method='modal'``: keep the lowest ``n_modes`` modes (default all).
    residual : bool
        ``method='modal'``: add the static residual of the omitted modes.

    Returns
    -------
    ndarray, shape (F, p, m), complex
        [m/N], [(m/s)/N] or [(m/s^2)/N] (transducers: their output per input unit).

    Raises
    ------
    ValueError
        ``method='modal'`` with an undamped mode and a frequency exactly equal
        to its natural frequency (the response is infinite there; no NaN is
        returned).

    Notes
    -----
    Eq. 17, 19 and 24 (with the damping term ``2 j zeta_n omega_n omega``).
    The damping must be proportional (Rayleigh or modal) for the modal sum to
    be exact; the direct solve takes the damping matrix as it is. The
    frequencies of a uniform lumped beam past the exact chain solve's range
    are flagged by :func:`frequency_response` (``fallback``), not here.
    """
    pm = _matrices(model, actuators, sensors, quantity)
    w = _omega(omega)
    method = check_choice("method", method, METHODS)
    return _receptance(pm, w, method, n_modes, residual)


def _matrices(model, actuators, sensors, quantity):
    from .plant import plant_matrices

    model = check_model("model", model)
    n = model.n_nodes
    acts = range(1, n + 1) if actuators is None else actuators
    sens = range(1, n + 1) if sensors is None else sensors
    if isinstance(acts, range):
        acts = tuple(acts)
    if isinstance(sens, range):
        sens = tuple(sens)
    return plant_matrices(model, acts, sens, quantity)


def _receptance(pm, w, method, n_modes, residual, info: dict | None = None) -> np.ndarray:
    from .._memory import check_count, estimate_frf
    from .._validation import check_bool

    residual = check_bool("residual", residual)
    if n_modes is not None:
        n_modes = check_int("n_modes", n_modes, 1, pm.model.n_dof)
    # bounded before anything is allocated (frequency_response and receptance_matrix)
    check_count("omega.size", w.size,
                estimate_frf(1, pm.output_matrix.shape[0], pm.input_matrix.shape[1],
                             pm.model.n_dof if n_modes is None else int(n_modes)),
                "the frequency response", "use fewer frequencies or fewer modes (n_modes)")
    if method == "direct":
        if n_modes is not None or residual:
            raise ValueError("n_modes and residual apply to method 'modal' only")
        from ..models.damping import ModalDamping
        from .plant import second_order_system

        if isinstance(pm.model.damping, ModalDamping) and pm.model.n_dof > DENSE_MODES_LIMIT:
            raise ValueError(f"method='direct' with modal damping needs the dense damping "
                             f"matrix of all {pm.model.n_dof} modes; the modal sum "
                             f"(method='modal') is exact for modal damping: use it")

        chain = _chain_response(pm, w)
        if chain is not None:
            if info is not None:
                _record_fallback(pm, w, chain, info)
            return chain
        return second_order_system(pm).frequency_response(w)
    H = _modal_receptance(pm.model, w, pm.input_matrix, pm.output_matrix, n_modes, residual)
    H = H + pm.feedthrough[None]
    k = pm.order
    return H * ((1j * w) ** k)[:, None, None] if k else H


#: the uniform-chain solve takes at most this many (sensor, actuator) node pairs
CHAIN_MAX_PAIRS = 256
#: frequencies per block of the uniform-chain solve (bounds its working storage)
CHAIN_BLOCK = 4096


@dataclass(frozen=True)
class _ChainModes:
    """The natural frequencies of the metadata of a direct response (no shapes)."""

    omega: np.ndarray

    @property
    def count(self) -> int:
        return int(self.omega.size)


def _chain_metadata(structure, omega):
    """Natural frequencies from the chain determinant (no eigen-solver), or None.

    Those up to max(omega) and the next one, or the lowest
    :data:`DIRECT_METADATA_MODES` without omega (they set the default grid).
    """
    from .._banded import chain_omega_max, lumped_chain_natural_frequencies

    par = _chain_parameters(structure)
    if par is None:
        return None
    scale, dm, a = par
    n = structure.n_dof
    limit = chain_omega_max(scale, dm, n)
    if omega is None:
        # the lowest DIRECT_METADATA_MODES, the default grid ending at 1.5 times the last
        count = DIRECT_METADATA_MODES
        hi = min(limit / 2.0, 1.2 * (np.pi * (count + 0.5) / n) ** 2 * np.sqrt(scale / dm))
    else:
        try:
            top = float(np.max(np.asarray(omega, dtype=float)))
        except (TypeError, ValueError):
            return None
        if not np.isfinite(top) or top > limit:
            return None
        count, hi = None, min(limit, 2.0 * top + 1.0)
    while True:                          # grid only as far as needed (its cost ~ range)
        wn = lumped_chain_natural_frequencies(scale, dm, a, n, hi)
        enough = wn.size >= count if count is not None else bool(np.any(wn > top))
        if enough or hi >= (limit / 2.0 if omega is None else limit):
            break
        hi = min(2.0 * hi, limit / 2.0 if omega is None else limit)
    if count is None:
        count = min(int(np.count_nonzero(wn <= top)) + 1, DIRECT_METADATA_MODES)
    elif wn.size < count:
        return None                      # the default grid would leave the chain's range
    wn = wn[:count]
    return _ChainModes(readonly(wn)) if wn.size else None


def _chain_parameters(model):
    """(scale, dm, a) of a LumpedBeam the chain solve takes, else None."""
    from .._banded import CHAIN_MIN_DOF
    from ..models.damping import RayleighDamping
    from ..models.lumped import LumpedBeam

    if type(model) is not LumpedBeam or not isinstance(model.damping, RayleighDamping) \
            or model.n_dof < CHAIN_MIN_DOF:
        return None
    # K = scale D^T D, M with a off the diagonal and the element mass dm
    return (model.joint_stiffness / model.element_length ** 2, model.element_mass,
            model.mass_coefficients[0])


def _chain_response(pm, w):
    """The direct response of a uniform lumped beam by the chain solve, or None.

    Applies to :class:`~beamavc.LumpedBeam` (exactly that class) with Rayleigh
    damping from :data:`beamavc._banded.CHAIN_MIN_DOF` nodes on, for up to
    :data:`CHAIN_MAX_PAIRS` (sensor row, actuator row) pairs, at the
    frequencies up to :func:`beamavc._banded.chain_omega_max`; the other
    frequencies and models take the banded elimination of
    :meth:`~beamavc.lti.second_order.SecondOrderSystem.frequency_response`.
    :func:`_record_fallback` flags the frequencies past the chain's range.
    """
    from .._banded import chain_omega_max, lumped_chain_solve

    model = pm.model
    par = _chain_parameters(model)
    if par is None:
        return None
    Bf = np.asarray(pm.input_matrix, dtype=float)
    S = np.asarray(pm.output_matrix, dtype=float)
    in_rows = np.flatnonzero(np.any(Bf != 0, axis=1))
    out_rows = np.flatnonzero(np.any(S != 0, axis=0))
    if in_rows.size * out_rows.size > CHAIN_MAX_PAIRS:
        return None
    scale, dm, a = par
    ray = (model.damping.alpha, model.damping.beta)
    inside = np.flatnonzero(w <= chain_omega_max(scale, dm, model.n_dof))
    G = np.empty((w.size, S.shape[0], Bf.shape[1]), dtype=complex)
    for f0 in range(0, inside.size, CHAIN_BLOCK):
        sel = inside[f0:f0 + CHAIN_BLOCK]
        G[sel] = lumped_chain_solve(scale, dm, a, w[sel], ray, model.n_dof, in_rows,
                                    Bf[in_rows], out_rows, S[:, out_rows])
    k = pm.order
    G[inside] += np.asarray(pm.feedthrough)[None]
    if k:
        G[inside] *= ((1j * w[inside]) ** k)[:, None, None]
    if inside.size < w.size:              # above the chain's range: the banded path
        from .plant import second_order_system

        rest = np.setdiff1d(np.arange(w.size), inside)
        G[rest] = second_order_system(pm).frequency_response(w[rest])
    return G


def _record_fallback(pm, w, G, info: dict) -> None:
    """``info['fallback']`` (F,) and ``info['fallback_error']`` (F,) of a chain response
    ``G``: the frequencies past :func:`beamavc._banded.chain_omega_max` (see
    :class:`FrequencyResponse`)."""
    from .._banded import chain_omega_max

    par = _chain_parameters(pm.model)
    if par is None:
        return
    rest = np.flatnonzero(w > chain_omega_max(par[0], par[1], pm.model.n_dof))
    info["fallback"] = np.isin(np.arange(w.size), rest)
    if rest.size:
        in_rows = np.flatnonzero(np.any(np.asarray(pm.input_matrix) != 0, axis=1))
        info["fallback_error"] = _fallback_error(pm, w, rest, G, in_rows)


def _fallback_error(pm, w, rest, G, in_rows) -> np.ndarray:
    """Estimated absolute error of the banded elimination past the chain's range (F,).

    That elimination carries the deviation from the exact factorisation of the
    lumped beam's integer stiffness pattern, so its error grows like
    ``eps N^2`` times the size of the solution (the module docstring,
    :meth:`~beamavc.lti.second_order.SecondOrderSystem.frequency_response`); past
    kappa L = 500 the waves are evanescent or damped within a few elements,
    so the solution is largest at the force: its driving-point response
    ``x_q`` (accurate: no cancellation) sets the scale. A far transfer
    smaller than the estimate is round-off. NaN at the other frequencies.
    """
    from dataclasses import replace

    from .plant import second_order_system

    n = pm.model.n_dof
    at_force = np.zeros((in_rows.size, n))
    at_force[np.arange(in_rows.size), in_rows] = 1.0
    drive = replace(pm, output_matrix=at_force, feedthrough=np.zeros((in_rows.size,
                                                                      pm.input_matrix.shape[1])),
                    order=0, outputs=pm.inputs[:1] * in_rows.size)
    X = second_order_system(drive).frequency_response(w[rest])          # (R, rows, m)
    S = np.asarray(pm.output_matrix, dtype=float)
    k = pm.order
    scale = np.max(np.abs(X), axis=(1, 2)) * float(np.max(np.sum(np.abs(S), axis=1))) \
        * np.abs(w[rest]) ** k
    scale = np.maximum(scale, np.max(np.abs(G[rest]), axis=(1, 2)))
    out = np.full(w.size, np.nan)
    out[rest] = np.finfo(float).eps * float(n) ** 2 * scale
    return out


def _modal_receptance(model, w, Bf, S, n_modes, residual) -> np.ndarray:
    N = model.n_dof
    m = N if n_modes is None else check_int("n_modes", n_modes, 1, N)
    if m == N and N > DENSE_MODES_LIMIT and not takes_rows(model):
        from .._memory import check_dense_memory

        check_dense_memory(N, "the full modal sum (all modes)", arrays=3, itemsize=8,
                           hint="pass n_modes (with residual=True) or method='direct'")
    from .plant import transducer_dofs

    modes = modes_with_rows(model, m, transducer_dofs(Bf, S))
    wn = modes.omega
    zn = np.asarray(model.damping_ratios(modes), dtype=float)
    Vq, Vr = modes.project(Bf).T, modes.project(S.T).T          # (m_in, modes), (p, modes)
    consts = Vr[:, None, :] * Vq[None, :, :]                      # (p, m_in, modes)
    kc = consts.reshape(-1, wn.size).T                            # (modes, p m_in)
    H = np.empty((w.size, kc.shape[1]), dtype=complex)
    step = max(1, (1 << 20) // max(wn.size, 1))       # frequencies per block: O(modes) each
    for lo in range(0, w.size, step):
        wb = w[lo:lo + step]
        # 1 / (x + j y) = (x - j y) / (x^2 + y^2), in real arithmetic (about 3x faster)
        x = (wn ** 2)[None, :] - (wb ** 2)[:, None]               # (F, modes)
        y = (2.0 * zn * wn)[None, :] * wb[:, None]
        den = x * x + y * y
        hit = den == 0                                            # exactly at an undamped pole
        if hit.any():
            i, j = np.argwhere(hit)[0]
            raise ValueError(f"omega = {float(wb[i])!r} rad/s is exactly the natural frequency "
                             f"of the undamped mode {j + 1} (infinite response); evaluate next "
                             "to it")
        d = 1.0 / den
        H[lo:lo + step] = (x * d) @ kc - 1j * ((y * d) @ kc)
    H = H.reshape(w.size, S.shape[0], Bf.shape[1])
    if residual and m < N:
        flex = S @ model.static_deflection(Bf)                    # exact K^-1 (p, m_in)
        R = flex - (consts / wn ** 2).sum(axis=-1)
        H = H + R[None, :, :]
    return H


@small_problem
def frequency_response(model, omega=None, actuator=1, sensor=None,
                       quantity: str | int | None = D.RESPONSE_QUANTITY, method: str = "modal",
                       n_modes: int | None = None, residual: bool = False,
                       label: str | None = None) -> FrequencyResponse:
    """SISO frequency response ``(j omega)^k H_{r,q}(j omega)`` of the beam.

    Parameters
    ----------
    model : StructuralModel (LumpedBeam, FEBeam, MatrixModel, ...)
    omega : array_like, optional
        Angular frequencies [rad/s]; default: :func:`frequency_grid` with 2000
        points over the range of ``beamavc frf``
        (:func:`beamavc.models.bands.default_frequency_range_hz`: from min(1 Hz,
        f_1 / 10) to max(2 kHz, 1.5 times the highest mode of the default
        band, at most the 10th mode)).
    actuator : int or transducer
        Node q of the force (1 = next to the clamp), default 1; or a
        transducer (:class:`~beamavc.transducers.PiezoPatch`,
        :class:`~beamavc.transducers.PointForce`, ...).
    sensor : int or transducer, optional
        Node r of the sensor, default N (the free end); or a transducer.
    quantity : {'displacement', 'velocity', 'acceleration'} or {0, 1, 2}, optional
        Output quantity; 'velocity' gives the j omega H_{N,1} of Fig. 5 (a
        charge read as 'velocity' is the current). Default 'displacement';
        a motion sensor transducer (VelocitySensor, Accelerometer) measures
        its own quantity unless another one is asked for explicitly.
    method, n_modes, residual
        See :func:`receptance_matrix`.
    label : str, optional
        Legend text (default describes N, mass model, nodes).

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    ValueError
        As :func:`receptance_matrix`, e.g. for an undamped model evaluated
        exactly at a natural frequency.

    Examples
    --------
    >>> from beamavc import LumpedBeam
    >>> r = frequency_response(LumpedBeam(), [0.0], quantity="displacement")
    >>> float(r.response.real[0]) > 0          # static tip deflection per newton
    True
    """
    from ..transducers import MotionSensor, has_transducers

    model = check_model("model", model)
    n = model.n_nodes
    sensor = n if sensor is None else sensor
    for name, value in (("actuator", actuator), ("sensor", sensor)):
        if isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be one node or transducer (a SISO response; use "
                             f"receptance_matrix for several), got {len(value)}")
    if not has_transducers(actuator, sensor):
        (actuator,) = check_nodes("actuator", actuator, n)
        (sensor,) = check_nodes("sensor", sensor, n)
    method = check_choice("method", method, METHODS)
    if isinstance(quantity, str) and quantity == D.RESPONSE_QUANTITY and \
            isinstance(sensor, MotionSensor):
        quantity = None                                  # the sensor's own quantity
    pm = _matrices(model, actuator, sensor, quantity)
    structure = pm.model
    from .plant import transducer_dofs

    rows = transducer_dofs(pm.input_matrix, pm.output_matrix)    # all the sums need
    if n_modes is not None:
        modes = modes_with_rows(structure, check_int("n_modes", n_modes, 1, structure.n_dof),
                                rows)
    elif method == "direct" and structure.n_dof > DIRECT_METADATA_MODES:
        # the direct solve needs no modes: keep a few for the resonance metadata
        # (and the default grid), not all N (an N x N eigenproblem); a uniform
        # lumped beam gives those within the asked range as zeros of its chain
        # determinant (no eigen-solver)
        modes = _chain_metadata(structure, omega)
        if modes is None:
            modes = structure.modes(DIRECT_METADATA_MODES)
    else:
        if structure.n_dof > DENSE_MODES_LIMIT and not takes_rows(structure):
            from .._memory import check_dense_memory

            check_dense_memory(structure.n_dof, "the full modal sum (all modes)", arrays=3,
                               itemsize=8, hint="pass n_modes (with residual=True) or "
                               "method='direct'")
        modes = modes_with_rows(structure, None, rows)
    if omega is None:       # the CLI's default range (beamavc.models.bands), 2000 points
        from ..models.bands import default_frequency_range_hz, valid_mode_count

        fmin, fmax = default_frequency_range_hz(
            np.asarray(modes.omega) / (2 * np.pi), total=modes.count,
            valid_modes=valid_mode_count(structure) if modes.count > 10 else None)
        omega = frequency_grid(2 * np.pi * fmin, 2 * np.pi * fmax, 2000,
                               natural_frequencies=modes.omega,
                               damping_ratios=structure.damping_ratios(modes))
    w = _omega(omega)
    info: dict = {}
    H = _receptance(pm, w, method, n_modes, residual, info)[:, 0, 0]
    describe = structure.describe()
    q = actuator if isinstance(actuator, int) else actuator.name
    r = sensor if isinstance(sensor, int) else sensor.name
    if label is None:
        desc = describe.get("mass_model", "")
        label = f"N = {n}{', ' + desc if desc else ''}, " + (
            f"H$_{{{r},{q}}}$" if isinstance(q, int) and isinstance(r, int)
            else f"{pm.inputs[0].name} -> {pm.outputs[0].name}")
    return FrequencyResponse(
        omega=w, response=H, quantity=QUANTITIES[pm.order], actuator=q, sensor=r,
        method=method,
        n_modes=(modes.count if method == "modal" else None), residual=bool(residual),
        natural_frequencies=modes.omega, damping_ratios=structure.damping_ratios(modes),
        label=label, model=describe, input=pm.inputs[0], output=pm.outputs[0],
        fallback=info.get("fallback", np.zeros(w.size, dtype=bool)),
        fallback_error=info.get("fallback_error", np.full(w.size, np.nan)))
