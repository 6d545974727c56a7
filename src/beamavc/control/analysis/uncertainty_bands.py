"""Uncertainty bands: the loop transfer over a parameter box, sampled and enclosed.

For a loop (SISO or MIMO, node channels, the full model) and a box of parameters
(``youngs_modulus``, ``density``, ``alpha``, ``beta``, ``gain``), at each frequency:

* **sampled**: the loop transfer L(jw) (:meth:`FeedbackLoop.loop_response`) of the
  loop rebuilt through the public API at the box's centre, vertices and random
  points;
* **enclosed**: a bound that holds for every point of the box. The open loop is
  the LFT of :func:`beamavc.control.analysis.mu.uncertain_pencil` (``open_loop=True``):
  ``L(delta) = L0 + (C R0 U) Delta (I - M Delta)^-1 (S V^H R0 B)`` with R0 the
  resolvent at the sub-box centre, so with D = diag(d_i I) scaling M,

      ||L(delta) - L0|| <= ||C R0 U D^-1|| ||D S V^H R0 B|| / (1 - sigma_max(D M D^-1))

  for every delta of the (sub-)box whenever sigma_max(D M D^-1) < 1 (a disk about
  L0 in the Nyquist plane; for MIMO loops a bound on the change of sigma_max(L),
  Weyl). Where it is not below 1 the box is bisected (widest parameter first,
  ``depth`` levels); what is left is reported as unbounded (inf). The gain scales
  L exactly (L = g L0), so a gain range multiplies the bounds. Floating point,
  norms inflated by 1e-9.

:func:`root_locus_cloud`: the closed-loop poles over the box and a range of gains
(sampled), any loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LoopBand", "RootLocusCloud", "loop_band", "root_locus_cloud"]

_SAFE = 1e-9


@dataclass(frozen=True)
class LoopBand:
    """The loop transfer over the box at each frequency (see :func:`loop_band`).

    Attributes
    ----------
    frequency_hz : ndarray (F,)
    nominal : ndarray
        L(jw) of the nominal loop: (F,) complex (SISO) or (F, m, m) (MIMO).
    samples : ndarray
        L(jw) at the sampled points of the box, (S, F) or (S, F, m, m).
    points : tuple of dict
        The sampled parameter points [SI].
    sampled_low, sampled_high : ndarray (F,)
        min / max over the samples of |L| (MIMO: of sigma_max(L)).
    enclosed_low, enclosed_high : ndarray (F,)
        Bounds of |L| (sigma_max(L)) over the whole box (0 / inf where not enclosed).
    disks : tuple
        Per frequency, an (n, 2) array of Nyquist disks (centre as complex in
        column 0, radius in column 1) whose union holds L over the box (SISO
        loops without a gain range; empty otherwise).
    """

    frequency_hz: np.ndarray
    nominal: np.ndarray
    samples: np.ndarray
    points: tuple
    sampled_low: np.ndarray
    sampled_high: np.ndarray
    enclosed_low: np.ndarray
    enclosed_high: np.ndarray
    disks: tuple
    names: tuple

    @property
    def is_mimo(self) -> bool:
        return self.nominal.ndim == 3

    def rows(self) -> list[list[float]]:
        """CSV rows: frequency_hz, nominal |L|, sampled low / high, enclosed low / high."""
        nom = _size(self.nominal)
        return [[float(f), float(a), float(b), float(c), float(d), float(e)] for
                f, a, b, c, d, e in zip(self.frequency_hz, nom, self.sampled_low,
                                        self.sampled_high, self.enclosed_low,
                                        self.enclosed_high)]

    HEADER = ("frequency_hz", "nominal_abs", "sampled_low", "sampled_high", "enclosed_low",
              "enclosed_high")

    def to_dict(self) -> dict:
        return {"frequency_hz": self.frequency_hz.tolist(),
                "nominal_abs": _size(self.nominal).tolist(),
                "sampled_low": self.sampled_low.tolist(),
                "sampled_high": self.sampled_high.tolist(),
                "enclosed_low": self.enclosed_low.tolist(),
                "enclosed_high": [h if math.isfinite(h) else None for h in
                                  self.enclosed_high.tolist()],
                "parameters": list(self.names), "samples": int(self.samples.shape[0])}


def _size(L: np.ndarray) -> np.ndarray:
    """|L| (F,) or sigma_max(L) per frequency (F, m, m)."""
    if L.ndim <= 1 or (L.ndim == 2 and L.shape[-1] != L.shape[-2]):
        return np.abs(L)
    return np.linalg.norm(L, 2, axis=(-2, -1))


def _samples(k: int, n: int, seed: int) -> np.ndarray:
    from .mu import box_samples

    return box_samples(k, n, seed)


def _enclose(lp, w: float, depth: int) -> list[tuple[complex | np.ndarray, float]]:
    """Disks (L0, radius) whose union holds L(jw) over the box (radius inf: not enclosed)."""
    from .mu import d_scaled_norm

    T0f, _, Sf, _ = lp.chart(w, False)
    Vh = lp.V.conj().T
    rep = np.repeat(np.arange(len(lp.sizes)), lp.sizes)
    out = []
    stack = [(np.zeros(len(lp.names)), np.ones(len(lp.names)), depth)]
    while stack:
        c, h, d = stack.pop()
        dc = np.repeat(c, lp.sizes)
        T0 = T0f + (lp.U * dc) @ Sf @ Vh                 # the pencil at the sub-box centre
        S = h[rep][:, None] * Sf                         # blocks scaled by the half-widths
        R_U = np.linalg.solve(T0, np.hstack([lp.U, lp.B]))
        RU, RB = R_U[:, :lp.U.shape[1]], R_U[:, lp.U.shape[1]:]
        L0 = -lp.C @ RB
        M = -S @ (Vh @ RU)
        mu, x = d_scaled_norm(M, lp.sizes)
        if mu < 1 - 1e-6:
            dd = np.exp(x[rep])
            left = np.linalg.norm((lp.C @ RU) / dd[None, :], 2)
            right = np.linalg.norm(dd[:, None] * (S @ (Vh @ RB)), 2)
            out.append((L0, left * right / (1 - mu) * (1 + _SAFE)))
        elif d > 0:
            i = int(np.argmax(h))
            for s in (-0.5, 0.5):
                cc, hh = c.copy(), h.copy()
                cc[i] += s * h[i]
                hh[i] = h[i] / 2
                stack.append((cc, hh, d - 1))
        else:
            out.append((L0, math.inf))
    return out


def loop_band(loop, ranges, frequency_hz, *, samples: int = 48, seed: int = 0,
              depth: int = 4, enclose: bool = True) -> LoopBand:
    """The loop transfer over the box, sampled and enclosed (see the module docstring).

    Parameters
    ----------
    loop : FeedbackLoop
        SISO or MIMO; continuous, node channels, the full model.
    ranges : str or mapping
        The box (:func:`beamavc.control.analysis.certify.parameter_ranges`), e.g.
        ``"youngs_modulus=5,alpha=50"`` or a study's ``[uncertain]`` table.
    frequency_hz : array_like
        Frequencies [Hz] (> 0).
    samples, seed : int
        Random points of the box besides its centre and vertices.
    depth : int
        Bisection levels of the box per frequency for the enclosure.
    enclose : bool
        Compute the enclosure (False: the samples only; enclosed_low = 0, high = inf,
        no disks).

    Returns
    -------
    LoopBand
    """
    from ..._validation import check_int
    from .certify import parameter_ranges
    from .mu import uncertain_pencil
    from .robust import loop_at

    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequency_hz must be finite frequencies > 0 Hz")
    n = check_int("samples", samples, 0)
    depth = check_int("depth", depth, 0, 12)
    box = parameter_ranges(loop, ranges)
    names = tuple(box)
    lo = np.array([box[k][0] for k in names])
    hi = np.array([box[k][1] for k in names])
    pts = tuple(dict(zip(names, (lo + hi) / 2 + (hi - lo) / 2 * d))   # the centre first
                for d in np.vstack([np.zeros(len(names)), _samples(len(names), n, seed)]))
    nominal = np.asarray(loop.loop_response(f))
    sampled = np.array([np.asarray(loop_at(loop, p).loop_response(f)) for p in pts])
    mags = np.array([_size(s) for s in sampled])
    structural = {k: v for k, v in box.items() if k != "gain"}
    g0 = float(loop.gain)
    glo, ghi = (box["gain"][0] / g0, box["gain"][1] / g0) if "gain" in box else (1.0, 1.0)
    if "gain" in box and g0 <= 0:
        raise ValueError(f"bands: a gain range needs a nominal gain > 0 (L = g L0), got {g0:g}")
    if glo < 0:
        raise ValueError("bands: the gain range must stay >= 0")
    low, high, disks = np.zeros(f.size), np.full(f.size, math.inf), []
    if not enclose:
        return LoopBand(f, nominal, sampled, pts, mags.min(axis=0), mags.max(axis=0), low,
                        high, (), names)
    if structural:                          # the LFT is centred on the box by itself
        lp = uncertain_pencil(loop, structural, open_loop=True)
    for i, fi in enumerate(f):
        if structural:
            parts = _enclose(lp, 2 * math.pi * fi, depth)
        else:
            parts = [(nominal[i], 0.0)]
        sizes = [(float(_size(np.asarray(L0)[None])[0]), r) for L0, r in parts]
        low[i] = glo * max(0.0, min(s - r for s, r in sizes))
        high[i] = ghi * max(s + r for s, r in sizes)
        if nominal.ndim == 1 and "gain" not in box:      # SISO Nyquist disks
            disks.append(np.array([[complex(np.asarray(L0).ravel()[0]), r]
                                   for L0, r in parts], dtype=complex))
    return LoopBand(f, nominal, sampled, pts, mags.min(axis=0), mags.max(axis=0), low, high,
                    tuple(disks), names)


@dataclass(frozen=True)
class RootLocusCloud:
    """Closed-loop poles [rad/s] over the box and the gains: ``poles[i, j]`` of point i at
    gain j (sampled), and the nominal loop's root locus ``nominal[j]``."""

    gains: np.ndarray
    poles: np.ndarray
    nominal: np.ndarray
    points: tuple


def root_locus_cloud(loop, ranges, gains, *, samples: int = 24, seed: int = 0):
    """Root loci of the loop rebuilt at sampled points of the box (vertices and random).

    Parameters
    ----------
    loop : FeedbackLoop
    ranges : str or mapping
        The box, without ``gain`` (the gains are the locus).
    gains : array_like
        Controller gains (MIMO: multipliers) >= 0.
    samples, seed : int

    Returns
    -------
    RootLocusCloud
    """
    from ..._validation import check_int
    from .certify import parameter_ranges
    from .robust import loop_at

    g = np.atleast_1d(np.asarray(gains, dtype=float))
    if g.size == 0 or not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError("gains must be finite gains >= 0")
    box = parameter_ranges(loop, ranges)
    if "gain" in box:
        raise ValueError("root_locus_cloud: the gains are the locus; leave gain out of the box")
    names = tuple(box)
    lo = np.array([box[k][0] for k in names])
    hi = np.array([box[k][1] for k in names])
    pts = tuple(dict(zip(names, (lo + hi) / 2 + (hi - lo) / 2 * d))
                for d in _samples(len(names), check_int("samples", samples, 0), seed))
    poles = np.array([[np.sort_complex(loop_at(loop, p).poles(gi)) for gi in g] for p in pts])
    nominal = np.array([np.sort_complex(loop.poles(gi)) for gi in g])
    return RootLocusCloud(g, poles, nominal, pts)
