"""Exact Euler-Bernoulli cantilever (clamped-free): the reference of eq. 14.

The eigenvalues lambda_n are the roots of ``cos(l) cosh(l) = -1``, computed
here for any n as roots of the well-scaled form ``cos(l) + 1/cosh(l) = 0``
(bracketed in [(n-1) pi, n pi], one root per bracket). Frequencies:

    omega_n = (lambda_n / L)^2 sqrt(E I / (rho S)).

Mode shapes use an overflow-free form of the classical
``cosh - cos - sigma (sinh - sin)`` so they stay accurate for any n.
"""

from __future__ import annotations

import math

import numpy as np

from ._validation import check_int
from .beam import Beam

__all__ = [
    "clamped_free_eigenvalues",
    "natural_frequencies",
    "natural_frequencies_hz",
    "mode_shape",
    "static_deflection",
]


def _root(n: int) -> float:
    from scipy.optimize import brentq

    def f(x: float) -> float:
        return math.cos(x) + 1.0 / math.cosh(x) if x < 700 else math.cos(x)

    a, b = (n - 1) * math.pi, n * math.pi
    if n == 1:
        a = 1.0  # f(0) = 2 > 0 and f(1) > 0: the first root lies in (1, pi)
    return brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


def clamped_free_eigenvalues(count: int) -> np.ndarray:
    """The first ``count`` roots lambda_n of cos(l) cosh(l) = -1 [-].

    Examples
    --------
    >>> clamped_free_eigenvalues(4).round(4)
    array([ 1.8751,  4.6941,  7.8548, 10.9955])
    """
    count = check_int("count", count, 1)
    return np.array([_root(n) for n in range(1, count + 1)])


def natural_frequencies(beam: Beam, count: int) -> np.ndarray:
    """Exact natural frequencies omega_n of the cantilever [rad/s] (eq. 14)."""
    lam = clamped_free_eigenvalues(count)
    return (lam / beam.length) ** 2 * math.sqrt(beam.flexural_rigidity / beam.mass_per_length)


def natural_frequencies_hz(beam: Beam, count: int) -> np.ndarray:
    """Exact natural frequencies f_n* of the cantilever [Hz] (eq. 14)."""
    return natural_frequencies(beam, count) / (2.0 * math.pi)


def mode_shape(beam: Beam, n: int, x: np.ndarray) -> np.ndarray:
    """Mass-normalised mode shape n at positions ``x`` [1/sqrt(kg)].

    Normalised so that ``integral rho S phi(x)^2 dx = 1`` over the beam, the
    continuum counterpart of V^T M V = I (eq. 18). Sign: positive at the
    free end, as for the lumped model.

    Parameters
    ----------
    beam : Beam
    n : int
        Mode number, >= 1.
    x : array_like
        Positions along the beam, 0 at the clamp [m].
    """
    n = check_int("n", n, 1)
    lam = clamped_free_eigenvalues(n)[-1]
    xi = np.asarray(x, dtype=float) / beam.length
    z = lam * xi
    # sigma = (cosh l + cos l) / (sinh l + sin l); write cosh z - sigma sinh z
    # without overflow: = e^{z-l} p + e^{-z} (1 + sigma) / 2, with
    # p = (sin l - cos l - e^{-l}) / (1 - e^{-2l} + 2 sin l e^{-l}).
    el = math.exp(-lam)
    sigma = (1 + el * el + 2 * math.cos(lam) * el) / (1 - el * el + 2 * math.sin(lam) * el)
    p = (math.sin(lam) - math.cos(lam) - el) / (1 - el * el + 2 * math.sin(lam) * el)
    phi = np.exp(z - lam) * p + 0.5 * np.exp(-z) * (1 + sigma) - np.cos(z) + sigma * np.sin(z)
    # integral_0^1 phi^2 dxi = 1 for this classical normalisation; the tip value is 2 (-1)^(n+1)
    phi = phi * (-1.0) ** (n + 1)
    return phi / math.sqrt(beam.mass)


def static_deflection(beam: Beam, force: float, x: np.ndarray) -> np.ndarray:
    """Deflection under a tip force, P x^2 (3L - x) / (6 E I) [m].

    Parameters
    ----------
    force : float
        Tip force [N], positive along +y.
    x : array_like
        Positions, 0 at the clamp [m].
    """
    x = np.asarray(x, dtype=float)
    return force * x ** 2 * (3 * beam.length - x) / (6 * beam.flexural_rigidity)
