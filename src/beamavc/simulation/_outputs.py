"""Outputs and energies of a simulation (package-internal).

:class:`LinearSource` evaluates displacements, velocities, accelerations,
forces and the exact energy integrals of a linear solution on demand;
:class:`ArraySource` serves the stored arrays of the RK4 path;
:func:`finish` builds the :class:`~.result.SimulationResult`.
"""

from __future__ import annotations

import numpy as np

from ..lti.discretise import augmented_generator, interval_quadratic
from .result import SimulationResult

__all__ = ["ArraySource", "LinearSource", "finish", "select_nodes"]


class LinearSource:
    """Evaluates the outputs of a linear solution on demand (internal).

    ``traj`` holds the states z_k; ``E`` (K, ne) the exogenous samples with
    ``foh`` flags; ``maps[name] = (Cz, De)``; ``force_cols`` lists
    (exogenous column, load pattern) of the disturbance forces (for their work).
    """

    def __init__(self, traj, E, foh, A, Be, maps, Sq, Sqd, w, zeta, V, Vq, h, jumps,
                 force_cols):
        self.traj, self.E, self.foh, self.A, self.Be = traj, E, foh, A, Be
        self.maps, self.Sq, self.Sqd, self.w, self.zeta = maps, Sq, Sqd, w, zeta
        self.V, self.Vq, self.h, self.jumps = V, Vq, h, jumps
        self.force_cols = force_cols
        self.K = traj.n_samples
        self._cache = {}

    def _out(self, name):
        Cz, De = self.maps[name]
        y = self.traj.apply(Cz)
        if De.size and np.any(De):
            y = y + self.E[:self.K] @ De.T
        return y

    def get(self, name):
        if name in self._cache:
            return self._cache[name]
        if name == "tip_displacement":
            Cz, _ = self.maps["displacement"]
            val = self.traj.apply(Cz[-1:])[:, 0]
        elif name in ("force", "command"):
            val = self._out(name)
            val = val[:, 0] if val.shape[1] == 1 else val       # (K,), or (K, m) MIMO
        elif name == "sensor":
            val = self._out(name)
            val = val[:, 0] if val.shape[1] == 1 else val
        elif name in ("displacement", "velocity", "acceleration"):
            val = self._out(name)
        elif name == "kinetic":
            qd = self.traj.apply(self.Sqd)
            val = 0.5 * np.einsum("ij,ij->i", qd, qd)
        elif name == "potential":
            q = self.traj.apply(self.w[:, None] * self.Sq)
            val = 0.5 * np.einsum("ij,ij->i", q, q)
        elif name in ("dissipated", "supplied", "disturbance_work"):
            self._energies()
            val = self._cache[name]
        else:  # pragma: no cover - internal
            raise KeyError(name)
        self._cache[name] = val
        return val

    def _energies(self):
        """Exact step integrals of the power terms (Van Loan), then cumulative sums."""
        nz = self.A.shape[0]
        zoh, foh = ~self.foh, self.foh
        Bz, Bf = self.Be[:, zoh], self.Be[:, foh]
        mz, mf = Bz.shape[1], Bf.shape[1]
        F = augmented_generator(self.A, Bz, Bf)
        na = F.shape[0]
        K, h = self.K, self.h
        E = self.E[:K]
        # a_k = [z_k; ez_k; ef_k; (ef_{k+1} - ef_k)/h] for k = 0..K-2
        Z = self.traj.states()
        a = np.zeros((K - 1, na))
        a[:, :nz] = Z[:-1]
        a[:, nz:nz + mz] = E[:-1, zoh]
        a[:, nz + mz:nz + mz + mf] = E[:-1, foh]
        a[:, nz + mz + mf:] = (E[1:, foh] - E[:-1, foh]) / h

        def rows_of(Cz, De):
            r = np.zeros((Cz.shape[0], na))
            r[:, :nz] = Cz
            r[:, nz:nz + mz] = De[:, zoh]
            r[:, nz + mz:nz + mz + mf] = De[:, foh]
            return r

        vel = np.zeros((self.Sqd.shape[0], na))
        vel[:, :nz] = self.Sqd                                  # q'
        Qd = vel.T @ (np.diag(2 * self.zeta * self.w) @ vel)
        f_row = rows_of(*self.maps["force"])
        vq_row = self.Vq.reshape(self.Vq.shape[0], -1).T @ vel   # one row per actuator
        Qs = f_row.T @ vq_row
        Qw = np.zeros((na, na))
        ecols = np.zeros((E.shape[1], na))
        ecols[np.flatnonzero(zoh), nz + np.arange(mz)] = 1.0
        ecols[np.flatnonzero(foh), nz + mz + np.arange(mf)] = 1.0
        for c, pattern in self.force_cols:
            Qw += np.outer(ecols[c], (pattern @ self.V) @ vel)
        out = {}
        for name, Q in (("dissipated", Qd), ("supplied", Qs), ("disturbance_work", Qw)):
            if not np.any(Q):
                out[name] = np.zeros(K)
                continue
            Wq = interval_quadratic(F, Q, h)
            inc = np.einsum("ij,ij->i", a @ Wq, a)
            out[name] = np.concatenate([[0.0], np.cumsum(inc)])
        if self.jumps:  # impulses: the kinetic-energy jump is work of the disturbance
            qd = Z @ self.Sqd.T
            extra = np.zeros(K)
            for k, dz in self.jumps.items():
                after = qd[k]
                before = after - self.Sqd @ dz
                extra[k] += 0.5 * (after @ after - before @ before)
            out["disturbance_work"] = out["disturbance_work"] + np.cumsum(extra)
        self._cache.update(out)


class ArraySource:
    """Outputs stored as arrays (the RK4 path of :mod:`.actuator`)."""

    def __init__(self, arrays):
        self.arrays = arrays

    def get(self, name):
        return self.arrays[name]


def finish(t, traj, method, stable, growth, diverged, loop, ic, src, meta, poles=None):
    n = traj.n_samples
    return SimulationResult(
        time_s=t[:n], method=method, stable=stable, growth_rate_per_s=growth,
        diverged=diverged, stop_time_s=float(t[n - 1]) if diverged else None,
        actuator_node=loop.actuator, sensor_node=loop.sensor, sensor_type=loop.sensor_type,
        initial=ic, metadata=meta, poles=poles, _source=src)


def select_nodes(res, model, node_list, why_not_rows):
    """The record restricted to ``node_list`` (and the tip), with why the complete
    modes were used when the model has a row-only solver."""
    from dataclasses import replace

    meta = dict(res.metadata)
    from ..models.modal import BANDED_LIMIT, takes_rows

    if why_not_rows and takes_rows(model) and model.n_dof > BANDED_LIMIT:
        meta["row_only_fallback"] = why_not_rows
    if node_list is None:
        return replace(res, metadata=meta) if meta != res.metadata else res
    tip = int(model.dof_map.nodes[model.tip_dof])
    keep = tuple(sorted(set(node_list) | {tip}))
    meta["tip_node"] = tip
    return replace(res, metadata=meta, nodes=keep)     # the record keeps their columns

