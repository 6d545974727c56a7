"""The result types of the loop analyses: one per analysis, for every loop.

:class:`CriticalGain` (:func:`~beamavc.control.critical_gain`),
:class:`RootLocus` (:func:`~beamavc.control.root_locus`),
:class:`BestDamping` (:func:`~beamavc.control.best_damping_gain`),
:class:`Margins` and :class:`Crossing` (:func:`~beamavc.control.all_margins`):
the same type for a SISO loop, a MIMO loop (its channel names in
``actuator_channels``/``sensor_channels``; the scalar gain a common
multiplier of the whole controller) and a ``(plant, controller)`` pair. A
leaf module: the analyses and their back ends import it, it imports none of
them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..._display import displayed
from ...lti.stability import damping_ratio, z_to_s

__all__ = ["BestDamping", "CriticalGain", "Crossing", "Margins", "RootLocus", "db"]


def db(ratio):
    if ratio is None:
        return None
    if ratio == 0:
        return -np.inf
    return float(20 * np.log10(ratio))


def _criticalgain_summary(r) -> list:
    rows = [
        ("gain", r.gain),
        ("status", r.status),
        ("crossover_hz", r.crossover_hz),
        ("unstable_mode", r.unstable_mode),
        ("stable_for_every_gain", r.stable_for_every_gain),
        ("unstable_for_every_gain", r.unstable_for_every_gain),
        ("sample_time", r.sample_time),
    ]
    if r.actuator_channels:
        rows.insert(4, ("channels", f"{len(r.actuator_channels)} x "
                                    f"{len(r.sensor_channels)}"))
    return rows


@displayed(_criticalgain_summary)
@dataclass(frozen=True)
class CriticalGain:
    """Result of :func:`critical_gain` (SISO and MIMO loops, plant-controller pairs).

    Attributes
    ----------
    gain : float or None
        Critical gain (T_D [N s/m] for velocity/PD feedback; the controller
        multiplier for other controllers; for a MIMO loop the common
        multiplier g of its whole controller, K -> g K): the loop is stable for
        ``0 < g < gain`` and not at ``gain``. Two sentinels, each with an
        explicit flag: ``0.0`` when the loop is unstable for every small
        gain > 0 (:attr:`unstable_for_every_gain`), None when it is stable
        for every gain >= 0 (:attr:`stable_for_every_gain`).
    crossover_hz : float or None
        Frequency at which the poles cross the stability boundary [Hz].
    unstable_mode : int or None
        1-based index of the structural mode that goes unstable.
    method_agreement : float or None
        Relative difference |g_a - g_b| / g_b of the frequency-response
        (a) and eigenvalue (b) methods (0.0 when both find no crossing), both
        on the plant the analysis ran on (:attr:`agreement_plant`): on a
        reduced plant it says nothing of the omitted modes, whose effect is
        :attr:`truncation_bound`.
    agreement_plant : str
        The plant both methods ran on: 'full model', or 'reduced plant (m of
        n modes)' (JSON ``method_agreement_plant``, next to
        ``truncation_bound``).
    frequency_gain, eigenvalue_gain : float or None
        The two estimates.
    status : str
        'stable below the critical gain', 'stable for every gain' or
        'unstable for every gain' (unstable for every small gain).
    crossings : tuple of (gain, hz)
        Every imaginary-axis (unit-circle) crossing found by method (a).
    open_loop_stable : bool
        Whether the loop at zero gain is asymptotically stable (False with an
        integrator in the loop, e.g. IFF g/s: its pole is at s = 0).
    open_loop : str
        How the loop at zero gain is stable
        (:func:`~beamavc.lti.stability.open_loop_status`): 'stable', 'marginally
        stable (integrator)' (the only poles not strictly stable are the
        controller's integrators at s = 0 / z = 1: marginal, not unstable),
        'marginally stable' or 'unstable'.
    stable_intervals : tuple of (low, high)
        Gain intervals of stability (``high`` = inf when unbounded) when they
        were determined (open loop not asymptotically stable, e.g. with an
        integrator: ``((0, g*), ...)`` when stable below the critical gain).
    unstable_modes : tuple of int
        Every structural mode with an unstable pole just above the critical
        gain (for ``gain == 0``: at a small gain), 1-based.
    gain_name, gain_unit : str
        'T_D' / 'N s/m' or 'gain' / '-'.
    n_modes : int or None
        Modes of the (reduced) modal plant the analysis ran on; None = all.
    truncation_bound : float or None
        When ``n_modes`` < the model's DOFs: a bound on the relative error
        ``|L0 - L0_m| / |L0_m|`` of the loop response at the crossover that the
        omitted modes can cause (see :func:`truncation_bound`); the relative
        error of the gain is of this order where the Nyquist curve crosses the
        negative real axis transversally. None when nothing was omitted (or the
        loop is sampled: no bound is derived there).
    path : str
        How method (b) confirmed the gain: 'secular' (the secular equation of
        the modal plant with every mode, :mod:`beamavc.control.secular`:
        Newton on the crossing pole, all closed-loop poles certified just
        below and above the gain), 'reduced secular' (the same on the
        retained modes of a reduced plant, ``n_modes``; what the omitted
        modes change is ``truncation_bound``) or 'full eigenvalues' (the
        dense closed-loop state matrix: loops of fewer than
        :data:`SECULAR_POLES_ABOVE` states, where it is faster; sampled loops,
        non-proportional damping (the physical plant, states [y, y']), or
        where the secular certificate failed).
    path_note : str
        Why the path is 'full eigenvalues' ('' otherwise).
    actuator_channels, sensor_channels : tuple of str
        MIMO loops: names of the actuator inputs and sensor outputs (empty for
        a SISO loop).
    determinant_residual : float or None
        MIMO loops: ``sigma_min(I + g* L0) / (1 + sigma_max(g* L0))`` at the
        crossover (0 for an exact crossing: the frequency-domain check).
    """

    gain: float | None
    crossover_hz: float | None
    unstable_mode: int | None
    method_agreement: float | None
    frequency_gain: float | None
    eigenvalue_gain: float | None
    status: str
    crossings: tuple[tuple[float, float], ...]
    open_loop_stable: bool
    stable_intervals: tuple[tuple[float, float], ...] = ()
    open_loop: str = "stable"
    unstable_modes: tuple[int, ...] = ()
    gain_name: str = "T_D"
    gain_unit: str = "N s/m"
    sample_time: float | None = None
    delay_samples: int = 0
    n_modes: int | None = None
    truncation_bound: float | None = None
    path: str = "full eigenvalues"
    path_note: str = ""
    agreement_plant: str = "full model"
    actuator_channels: tuple = ()
    sensor_channels: tuple = ()
    determinant_residual: float | None = None

    @property
    def stable_for_every_gain(self) -> bool:
        """True when no gain >= 0 destabilises the loop (then ``gain`` is None)."""
        return self.gain is None

    @property
    def unstable_for_every_gain(self) -> bool:
        """True when every small gain > 0 is unstable (then ``gain`` is 0.0)."""
        return self.gain == 0.0

    def to_dict(self) -> dict:
        d = {"critical_gain": self.gain, "crossover_hz": self.crossover_hz,
             "stable_for_every_gain": self.stable_for_every_gain,
             "unstable_for_every_gain": self.unstable_for_every_gain,
             "unstable_mode": self.unstable_mode,
             "method_agreement": self.method_agreement,
             "frequency_method_gain": self.frequency_gain,
             "eigenvalue_method_gain": self.eigenvalue_gain, "status": self.status,
             "open_loop_stable": self.open_loop_stable, "open_loop": self.open_loop,
             "crossings": [{"gain": g, "hz": f} for g, f in self.crossings],
             "stable_intervals": [list(iv) for iv in self.stable_intervals],
             "unstable_modes": list(self.unstable_modes),
             "gain_name": self.gain_name, "gain_unit": self.gain_unit,
             "sample_time": self.sample_time, "delay_samples": self.delay_samples,
             "n_modes": self.n_modes, "truncation_bound": self.truncation_bound}
        d.update(method_agreement_plant=self.agreement_plant, path=self.path,
                 path_note=self.path_note)
        if self.actuator_channels:            # a MIMO loop: its channels
            d.update(actuator_channels=list(self.actuator_channels),
                     sensor_channels=list(self.sensor_channels),
                     determinant_residual=self.determinant_residual)
        return d


def _bestdamping_summary(r) -> list:
    return [
        ("gain", r.gain),
        ("min_damping", r.min_damping),
        ("mode", r.mode),
    ]


@displayed(_bestdamping_summary,
           table=lambda r: r.analysis.table() if hasattr(r.analysis, "table") else None)
@dataclass(frozen=True)
class BestDamping:
    """Result of :func:`best_damping_gain`.

    Attributes
    ----------
    gain : float
        Gain maximising the smallest damping ratio of the closed-loop
        structural poles [N s/m for T_D].
    min_damping : float
        That smallest damping ratio [-].
    mode : int
        The mode that has it (1-based).
    analysis : LoopAnalysis
        The loop at that gain.
    damping_modes : tuple of int or None
        The modes of the objective (None: all).
    degenerate, at_stability_limit : bool
        The optimum is a vanishing gain / the critical gain (see
        :func:`best_damping_gain`).
    actuator_channels, sensor_channels : tuple of str
        MIMO loops: the channel names (``gain`` is then the multiplier of the
        whole controller); empty for a SISO loop.
    """

    gain: float
    min_damping: float
    mode: int
    analysis: object
    damping_modes: tuple[int, ...] | None = None
    degenerate: bool = False
    at_stability_limit: bool = False
    actuator_channels: tuple = ()
    sensor_channels: tuple = ()


def _rootlocus_summary(r) -> list:
    return [
        ("gains", len(r.gains)),
        ("max_gain", float(r.gains.max()) if len(r.gains) else None),
        ("critical_gain", getattr(r.critical, "gain", None)),
        ("gain_name", r.gain_name),
        ("sample_time", r.sample_time),
    ]


def _rootlocus_frame(r) -> list[dict]:
    """One row per gain and branch (the CSV of ``beamavc rlocus``)."""
    s, z = r.s_poles, r.damping
    return [{"gain": float(g), "branch": j + 1, "real": float(s[i, j].real),
             "imag": float(s[i, j].imag), "damping": float(z[i, j])}
            for i, g in enumerate(r.gains) for j in range(s.shape[1])]


@displayed(_rootlocus_summary, frame=_rootlocus_frame)
@dataclass(frozen=True, eq=False)
class RootLocus:
    """Result of :func:`root_locus`.

    Attributes
    ----------
    gains : ndarray
        Gains, ascending, starting at 0 (T_D [N s/m] for velocity/PD feedback).
    poles : ndarray
        (len(gains), n_poles) closed-loop poles, column j one tracked branch;
        s [rad/s] for a continuous loop, z for a sampled one.
    critical : CriticalGain
        The stability margin of the loop.
    sample_time : float or None
    gain_name, gain_unit : str
    path : str
        How the poles were computed: 'secular' (roots of the secular equation
        of the modal plant, certified per gain: by continuation, every branch
        tracked by construction, or for a small loop all gains at once from one
        stacked dense eigenvalue call, branches matched from gain to gain; see
        :mod:`beamavc.control.secular`) or 'full eigenvalues' (the dense
        closed-loop state matrix per gain, branches matched by a minimum
        total-distance assignment: sampled loops, plants the secular path
        does not cover, or when its certificate failed; MIMO loops).
    actuator_channels, sensor_channels : tuple of str
        MIMO loops: the channel names (``gains`` are then multipliers of the
        whole controller, K -> g K); empty for a SISO loop.
    """

    gains: np.ndarray
    poles: np.ndarray
    critical: object
    sample_time: float | None = None
    gain_name: str = "T_D"
    gain_unit: str = "N s/m"
    path: str = "full eigenvalues"
    actuator_channels: tuple = ()
    sensor_channels: tuple = ()

    @property
    def s_poles(self) -> np.ndarray:
        """Poles as s [rad/s] (ln(z) / Ts for a sampled loop; a delay pole z = 0 maps to
        Re(s) = -inf)."""
        if self.sample_time is None:
            return self.poles
        return z_to_s(self.poles, self.sample_time)

    @property
    def damping(self) -> np.ndarray:
        """Damping ratio -Re(s)/|s| of every pole [-]."""
        return damping_ratio(self.s_poles)      # delay poles z = 0: 1

    def to_dict(self) -> dict:
        s = self.s_poles
        return {"gains": self.gains.tolist(), "poles_real": s.real.tolist(),
                "poles_imag": s.imag.tolist(), "critical_gain": self.critical.gain,
                "crossover_hz": self.critical.crossover_hz,
                "unstable_mode": self.critical.unstable_mode,
                "sample_time": self.sample_time, "gain_name": self.gain_name,
                "gain_unit": self.gain_unit, "path": self.path,
                **({"actuator_channels": list(self.actuator_channels),
                    "sensor_channels": list(self.sensor_channels)}
                   if self.actuator_channels else {})}


@dataclass(frozen=True)
class Crossing:
    """One crossover of the loop L(j w) = g0 L0(j w).

    Attributes
    ----------
    frequency_hz : float
        Frequency of the crossover [Hz].
    kind : str
        'phase_crossover' (L real negative; ``value`` is the gain factor
        g_c / g0 that puts L on -1 there) or 'gain_crossover' (|L| = 1;
        ``value`` is the phase margin there [deg]).
    value : float
        See ``kind``.
    delay_margin_s : float or None
        For a gain crossover: the added delay that puts it on -1 [s].
    gain : float or None
        For a phase crossover: the absolute gain g_c = value x g0.
    """

    frequency_hz: float
    kind: str
    value: float
    delay_margin_s: float | None = None
    gain: float | None = None

    def to_dict(self) -> dict:
        """JSON form; ``gain`` (the absolute crossing gain g_c of a phase crossover,
        None for a gain crossover) and ``hz`` keep the keys of the earlier
        ``crossings`` list of ``beamavc margin --json``."""
        d = {"frequency_hz": self.frequency_hz, "kind": self.kind, "value": self.value}
        if self.kind == "phase_crossover":
            d["gain_margin_db"] = db(self.value)
        else:
            d["delay_margin_s"] = self.delay_margin_s
        d["gain"] = self.gain
        d["hz"] = self.frequency_hz
        return d


def _margins_summary(r) -> list:
    return [
        ("gain", r.gain),
        ("stable", r.stable),
        ("gain_margin", r.gain_margin),
        ("phase_margin_deg", r.phase_margin_deg),
        ("delay_margin_s", r.delay_margin_s),
        ("disk_margin", r.disk_margin),
        ("crossings", len(r.crossings)),
    ]


def _margins_frame(r) -> list[dict]:
    """One row per crossover (the ``crossings`` of ``beamavc margin --json``)."""
    return [{"frequency_hz": c.frequency_hz, "kind": c.kind, "value": c.value,
             "delay_margin_s": c.delay_margin_s, "gain": c.gain} for c in r.crossings]


@displayed(_margins_summary, frame=_margins_frame)
@dataclass(frozen=True)
class Margins:
    """Result of :func:`all_margins` (see the module docstring for the definitions).

    Attributes
    ----------
    gain : float
        Operating gain g0 (the controller's gain).
    stable : bool
        Closed loop at g0 asymptotically stable (eigenvalues).
    gain_margin, lower_gain_margin : float or None
        g_high / g0 (inf: stable for every larger gain) and g_low / g0 (0:
        stable down to zero gain); None when the loop is unstable at g0.
    gain_margin_hz, lower_gain_margin_hz : float or None
        Phase-crossover frequencies of the two bounds [Hz].
    phase_margin_deg, phase_margin_hz : float or None
        Smallest |phase margin| over the gain crossovers [deg] and its
        frequency [Hz]; inf (and None) without a gain crossover.
    delay_margin_s, delay_margin_hz : float or None
        Smallest delay margin [s] and its crossover [Hz]; inf (None) without one.
    crossings : tuple of Crossing
        Every phase and gain crossover, by frequency.
    disk_margin : float
        Balanced disk margin alpha = 2 / max|S - T| (0 if unstable).
    disk_gain_margin : tuple of float
        Gain factors (low, high) of the disk [-].
    disk_phase_margin_deg : float
        Phase of the disk, 2 atan(alpha / 2) [deg].
    disk_margin_hz : float or None
        Frequency of max|S - T| [Hz].
    sensitivity_peak, sensitivity_peak_hz : float
        max|S| and where.
    complementary_peak, complementary_peak_hz : float
        max|T| and where.
    critical_gains : tuple of float
        Gains g_c at every phase crossover (absolute, not relative).
    eigenvalue_check : float
        Largest relative distance between a frequency-domain gain bound and
        the eigenvalue bisection (0 when every bound was confirmed as found).
    frequency_hz, sensitivity, complementary : ndarray
        The grid [Hz] and S, T on it (complex), read-only (MIMO loops: the
        largest singular values sigma_max(S), sigma_max(T), real).
    channels : tuple of dict
        MIMO loops: the loop-at-a-time margins, one per actuator (``channel``,
        ``gain_margin``, ``gain_margin_db``, ``lower_gain_margin``,
        ``phase_margin_deg``, ``delay_margin_s``, ``disk_margin``, ...);
        empty for a SISO loop (and a sampled MIMO loop).
    critical_gain : float or None
        MIMO loops: the critical multiplier g* (``gain_margin`` = g* / g0).
    multivariable : bool
        True for a MIMO loop (``gain`` is then a multiplier of the whole
        controller, ``disk_margin`` the multivariable one at the plant input).
    """

    gain: float
    stable: bool
    gain_margin: float | None
    lower_gain_margin: float | None
    gain_margin_hz: float | None
    lower_gain_margin_hz: float | None
    phase_margin_deg: float
    phase_margin_hz: float | None
    delay_margin_s: float
    delay_margin_hz: float | None
    crossings: tuple[Crossing, ...]
    disk_margin: float
    disk_gain_margin: tuple[float, float]
    disk_phase_margin_deg: float
    disk_margin_hz: float | None
    sensitivity_peak: float
    sensitivity_peak_hz: float | None
    complementary_peak: float
    complementary_peak_hz: float | None
    critical_gains: tuple[float, ...]
    eigenvalue_check: float
    frequency_hz: np.ndarray = field(repr=False)
    sensitivity: np.ndarray = field(repr=False)
    complementary: np.ndarray = field(repr=False)
    channels: tuple = ()
    critical_gain: float | None = None
    multivariable: bool = False

    @property
    def gain_margin_db(self) -> float | None:
        return db(self.gain_margin)

    @property
    def lower_gain_margin_db(self) -> float | None:
        return db(self.lower_gain_margin)

    def to_dict(self) -> dict:
        """JSON-ready keys (inf and -inf become None in the CLI's JSON writer)."""
        return {"gain": self.gain, "stable_at_gain": self.stable,
                "gain_margin": self.gain_margin, "gain_margin_db": self.gain_margin_db,
                "gain_margin_hz": self.gain_margin_hz,
                "lower_gain_margin": self.lower_gain_margin,
                "lower_gain_margin_db": self.lower_gain_margin_db,
                "lower_gain_margin_hz": self.lower_gain_margin_hz,
                "phase_margin_deg": self.phase_margin_deg,
                "phase_margin_hz": self.phase_margin_hz,
                "delay_margin_s": self.delay_margin_s, "delay_margin_hz": self.delay_margin_hz,
                "crossings": [c.to_dict() for c in self.crossings],
                "disk_margin": self.disk_margin,
                "disk_gain_margin": list(self.disk_gain_margin),
                "disk_phase_margin_deg": self.disk_phase_margin_deg,
                "disk_margin_hz": self.disk_margin_hz,
                "sensitivity_peak": self.sensitivity_peak,
                "sensitivity_peak_hz": self.sensitivity_peak_hz,
                "complementary_peak": self.complementary_peak,
                "complementary_peak_hz": self.complementary_peak_hz,
                "margins_eigenvalue_check": self.eigenvalue_check,
                **({"critical_gain": self.critical_gain,
                    "loop_at_a_time": [dict(c) for c in self.channels]}
                   if self.multivariable else {})}


