"""Passive damping models: Rayleigh (eq. 16) and modal (a ratio per mode).

Both are *proportional*: the modes of the undamped beam diagonalise the
damping matrix, so mode n decays with ratio ``zeta_n`` and the modal
superposition of eq. 24 is exact.

Notes
-----
For C = alpha M + beta K, the modal equation is
``q'' + (alpha + beta omega_n^2) q' + omega_n^2 q = 0``, so
``2 zeta_n omega_n = alpha + beta omega_n^2`` and

    zeta_n = alpha / (2 omega_n) + beta omega_n / 2
           = alpha / (4 pi f_n) + pi beta f_n.

The paper (section 2.3) prints ``xi = pi (alpha / f0 + beta f0)``, whose
first term is 4 pi^2 times too large; see the reproduction notes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import defaults
from .._validation import check_nonnegative, check_positive

__all__ = ["RayleighDamping", "ModalDamping", "NO_DAMPING", "PAPER_DAMPING",
           "FREE_STRUCTURE_DAMPING", "Damping", "default_damping"]


@dataclass(frozen=True)
class RayleighDamping:
    """Rayleigh damping C = alpha M + beta K (eq. 16).

    Parameters
    ----------
    alpha : float
        Mass-proportional coefficient [1/s]. Paper: 0.159.
    beta : float
        Stiffness-proportional coefficient [s]. Paper: 4.11e-5.
    """

    alpha: float = defaults.ALPHA
    beta: float = defaults.BETA

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", check_nonnegative("alpha", self.alpha, "1/s"))
        object.__setattr__(self, "beta", check_nonnegative("beta", self.beta, "s"))

    @property
    def is_zero(self) -> bool:
        """True when the beam is undamped."""
        return self.alpha == 0.0 and self.beta == 0.0

    def ratios(self, omega: np.ndarray) -> np.ndarray:
        """Modal damping ratios zeta_n = alpha/(2 omega_n) + beta omega_n/2 [-].

        Parameters
        ----------
        omega : array_like
            Undamped natural frequencies [rad/s], > 0.
        """
        omega = np.asarray(omega, dtype=float)
        return self.alpha / (2.0 * omega) + self.beta * omega / 2.0

    def matrix(self, mass, stiffness, modes=None):
        """Damping matrix alpha M + beta K (same storage as the inputs) [N s/m]."""
        return self.alpha * mass + self.beta * stiffness

    def describe(self) -> str:
        return f"Rayleigh (alpha = {self.alpha:g} 1/s, beta = {self.beta:g} s)"

    def as_dict(self) -> dict:
        """Plain data for JSON metadata."""
        return {"kind": "rayleigh", "alpha": self.alpha, "beta": self.beta}

    @classmethod
    def from_ratios(cls, zeta1: float, f1_hz: float, zeta2: float, f2_hz: float
                    ) -> RayleighDamping:
        """Rayleigh damping with damping ratio ``zeta1`` at ``f1_hz`` and ``zeta2`` at ``f2_hz``.

        Solves ``zeta_i = alpha / (2 omega_i) + beta omega_i / 2`` (i = 1, 2,
        omega_i = 2 pi f_i) in closed form::

            alpha = 2 w1 w2 (zeta1 w2 - zeta2 w1) / (w2^2 - w1^2)
            beta  = 2 (zeta2 w2 - zeta1 w1) / (w2^2 - w1^2)

        Parameters
        ----------
        zeta1, zeta2 : float
            Target damping ratios [-], >= 0.
        f1_hz, f2_hz : float
            Frequencies where they apply [Hz], > 0 and different.

        Raises
        ------
        ValueError
            If the pair is out of Rayleigh damping's reach (alpha or beta
            would be negative): for f1 < f2 it needs
            f1/f2 <= zeta2/zeta1 <= f2/f1.

        Examples
        --------
        >>> d = RayleighDamping.from_ratios(0.01, 10.0, 0.02, 200.0)
        >>> d.ratios(2 * np.pi * np.array([10.0, 200.0])).round(6)
        array([0.01, 0.02])
        """
        z1 = check_nonnegative("zeta1", zeta1)
        z2 = check_nonnegative("zeta2", zeta2)
        f1 = check_positive("f1", f1_hz, "Hz")
        f2 = check_positive("f2", f2_hz, "Hz")
        if abs(f2 - f1) <= 1e-9 * max(f1, f2):
            raise ValueError(f"f1 and f2 must differ (two frequencies fix alpha and beta), "
                             f"got f1 = {f1:g} Hz, f2 = {f2:g} Hz")
        w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
        den = w2 * w2 - w1 * w1
        alpha = 2 * w1 * w2 * (z1 * w2 - z2 * w1) / den
        beta = 2 * (z2 * w2 - z1 * w1) / den
        # negative beyond round-off of the two differences (a pair on the edge gives 0)
        neg_alpha = (z1 * w2 - z2 * w1) * np.sign(den) < -1e-12 * (z1 * w2 + z2 * w1)
        neg_beta = (z2 * w2 - z1 * w1) * np.sign(den) < -1e-12 * (z2 * w2 + z1 * w1)
        if neg_alpha or neg_beta:
            lo, hi = sorted((f1, f2))
            zlo, zhi = (z1, z2) if f1 < f2 else (z2, z1)
            which = "alpha" if neg_alpha else "beta"
            raise ValueError(
                f"rayleigh ratios (zeta {z1:g} at {f1:g} Hz, zeta {z2:g} at {f2:g} Hz) are out "
                f"of reach of Rayleigh damping ({which} would be negative); valid: the ratio "
                f"at {hi:g} Hz over the ratio at {lo:g} Hz in [{lo / hi:.4g}, {hi / lo:.4g}], "
                f"got {zhi / zlo if zlo else math.inf:.4g}; use modal damping for other targets")
        return cls(max(float(alpha), 0.0), max(float(beta), 0.0))


@dataclass(frozen=True)
class ModalDamping:
    """A damping ratio per mode (modal damping).

    Parameters
    ----------
    values : float or sequence of float
        Damping ratio zeta_n >= 0 of each mode, lowest first [-]. A single
        value applies to every mode; a sequence shorter than the number of
        modes is extended with its last value.
    """

    values: tuple[float, ...] | float = (0.01,)

    def __post_init__(self) -> None:
        from .._validation import check_array

        values = np.atleast_1d(check_array("values", self.values, "damping ratios >= 0",
                                           finite=False)).ravel()
        if values.size == 0:
            raise ValueError("ratios must hold at least one damping ratio >= 0, got none")
        checked = tuple(check_nonnegative(f"ratios[{i}]", float(v)) for i, v in enumerate(values))
        object.__setattr__(self, "values", checked)

    @property
    def is_zero(self) -> bool:
        return all(r == 0.0 for r in self.values)

    def ratios(self, omega: np.ndarray) -> np.ndarray:
        """Damping ratio of each mode whose frequency is given in ``omega`` [-]."""
        n = np.asarray(omega).size
        r = np.asarray(self.values, dtype=float)
        if r.size >= n:
            return r[:n].copy()
        return np.concatenate([r, np.full(n - r.size, r[-1])])

    def matrix(self, mass, stiffness, modes=None):
        """Damping matrix M V diag(2 zeta omega) V^T M from the full modal set [N s/m].

        Parameters
        ----------
        modes : Modes
            All modes of the model (mass-normalised), required.
        """
        if modes is None:
            raise ValueError("modes must be given to build a modal damping matrix")
        from .modal import require_complete

        V = require_complete(modes, "the modal damping matrix M V diag(2 zeta omega) V^T M")
        c = 2.0 * self.ratios(modes.omega) * modes.omega
        MV = mass @ V
        return (MV * c) @ MV.T

    def as_dict(self) -> dict:
        """Plain data for JSON metadata."""
        return {"kind": "modal", "ratios": list(self.values)}

    def describe(self) -> str:
        if len(self.values) == 1:
            return f"modal (zeta = {self.values[0]:g} for every mode)"
        return "modal (zeta = " + ", ".join(f"{r:g}" for r in self.values) + ")"


Damping = RayleighDamping | ModalDamping

#: The paper's damping (section 2.3).
PAPER_DAMPING = RayleighDamping(defaults.ALPHA, defaults.BETA)
#: The undamped beam of section 2.4.
NO_DAMPING = RayleighDamping(0.0, 0.0)
#: The default of a structure with rigid-body modes (free-free, pinned-free, ...): the
#: paper's stiffness-proportional part only. Its mass-proportional part alpha M is a
#: dashpot from every point to the ground, which a floating structure does not have: it
#: would damp the rigid-body motion (a decaying drift instead of a free one) and the
#: rigid-body line of every FRF (-1/(m omega^2) becomes -1/(m omega (omega - j alpha))).
FREE_STRUCTURE_DAMPING = RayleighDamping(0.0, defaults.BETA)


def default_damping(n_rigid_body_modes: int = 0) -> RayleighDamping:
    """The damping a model gets when none is given.

    The paper's Rayleigh damping (section 2.3), or for a structure with
    rigid-body modes its stiffness-proportional part only
    (:data:`FREE_STRUCTURE_DAMPING`: ``beta K`` leaves the rigid-body modes
    undamped, as a floating structure is); give alpha explicitly to have it.

    Parameters
    ----------
    n_rigid_body_modes : int
        Rigid-body modes of the structure (``Structure.n_rigid_body_modes``).

    Examples
    --------
    >>> default_damping(0) == PAPER_DAMPING, default_damping(2).alpha
    (True, 0.0)
    """
    return FREE_STRUCTURE_DAMPING if n_rigid_body_modes else PAPER_DAMPING
