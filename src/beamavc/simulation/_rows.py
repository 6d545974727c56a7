"""The time simulation on row-only modes (package-internal).

A large model's all-mode solve keeps only the mode-shape rows that are asked
for (``model.modes(dofs=...)``, :mod:`beamavc.models.banded_eigen`: O(N^2)
time, O(N) memory per mode). :func:`plan` decides whether a simulation needs
no more than such rows: open loop or a continuous SISO loop with static
feedback (velocity, displacement, PD, acceleration), started from rest or
from the static deflection under a point force (the release test, eq. 26),
without disturbances, gravity, sensor noise or an actuator model. Then
:func:`solve` computes the response from the rows alone:

* the initial state in modal coordinates from the load's row: with
  mass-normalised modes ``K phi_i = w_i^2 M phi_i``, so ``q0 = V^T M K^-1 f
  = V^T f / w^2`` (one row of V for a point force), ``q0' = 0``;
* the closed-loop poles mu_j: the certified roots of the loop's secular
  equation (:mod:`beamavc.control.secular`, THE closed-loop pole solver of
  a modal plant under SISO feedback), O(N^2);
* the residue of each output row c at each pole, from Sherman-Morrison on
  ``A_cl = A + b k^T`` (``R(s) = (sI - A)^-1`` block-diagonal in the modes):
  ``Y(s) = c R x0 + (c R b)(k^T R x0) / (1 - k^T R b)``, whose poles are the
  roots of the secular function F, so ``r_j = (c R b)(k^T R x0) / F_SM'(mu_j)``
  with ``F_SM = 1 - k^T R b``. Each factor is a modal sum, O(N) per pole;
  with the root written about its origin pole ``mu = o + delta`` the own
  mode's term is formed without cancellation (``delta * (c R b)`` etc.), so a
  pole that barely moves keeps its residue's digits. O(N^2) in all, in
  cache-sized blocks, no N x N array;
* ``y(t_k) = sum_j w_j Re(r_j z_j^k)``, ``z_j = exp(mu_j h)``, by the power
  tables of :class:`._engine.FreeTrajectory` (``z^(a + B b) = z^a (z^B)^b``,
  B ~ sqrt(K): round-off ~ 2 sqrt(K) eps per term); the sample at t = 0 is
  the initial state itself, ``c x0``.

Accuracy: each term carries the pole's error times t (``|d mu| t``, with the
certified roots' ``|d mu| ~ eps |mu|``, the dense path's eps ||A|| t bound
restricted to the modes that have not decayed) plus the power tables'
2 sqrt(K) eps, relative to ``sum_j |r_j|``. The small real poles of heavily
overdamped modes cluster at -1/beta (Rayleigh damping), where the secular
roots are not resolved individually (:mod:`beamavc.control.secular`): their
residues are good only to ~ eps times the sum of their moduli (large for a
velocity or acceleration output), an error that has decayed by
``exp(-h / beta)`` at the first sample after t = 0 (e^-10 and less for the
lumped beam at 10 kHz) - t = 0 itself is the exact initial state.

What needs complete shapes (every degree of freedom's row) is not available
on this path; the record says which nodes it holds (``result.nodes``) and
the energies raise a one-line ValueError.
"""

from __future__ import annotations

import numpy as np

from ..lti import stability
from . import _engine as eng
from ._eigen import conjugate_halves

__all__ = ["ROW_ONLY_UNAVAILABLE", "RowSource", "plan", "simulate_rows", "solve"]

#: the one line saying what a record on row-only modes does not have
ROW_ONLY_UNAVAILABLE = ("{what} of a simulation on row-only modes (N = {n}: the all-mode "
                        "solve keeps the rows of the transducers, the load and "
                        "simulate(..., nodes=[...]) only) needs every degree of freedom's "
                        "mode-shape row; pass nodes=[...] for node responses, or call "
                        "model.modes() before simulate for the complete shapes (O(N^3))")
#: up to this many degrees of freedom a record on row-only modes computes what needs every
#: row (every node's response, the energies) on first use by the complete-modes path
#: (the record of simulate(..., nodes=None) keeps its shape; N = 2000: ~10 s, 0.3 GB)
COMPLETE_ON_DEMAND_MAX = 2000

EPS = float(np.finfo(float).eps)
#: the reason of the complete-modes path when nothing needs it but the shapes are known
AT_HAND = "the complete modes are at hand (small model or cached)"


class RowsUnavailable(Exception):
    """The row-only solve cannot be done (the reason): the complete-modes path runs."""


class RowPlan:
    """What a row-only simulation needs (internal): the loop, the rows and q0's load."""

    def __init__(self, model, loop, kernel, sec, dofs, load, nodes, tip_node):
        self.model, self.loop, self.algebra, self.sec = model, loop, kernel, sec
        self.dofs, self.load, self.nodes, self.tip_node = dofs, load, nodes, tip_node


def plan(model, controller, ic, dists, gravity, actuator_model, sensor_noise, nodes,
         explicit):
    """A :class:`RowPlan` when the simulation needs only mode-shape rows and the model's
    all-mode solve gives rows only (a large model), else ``(None, reason)``.

    ``explicit``: the loop settings given to simulate (actuator, sensor, quantity,
    sample_time, delay_samples).
    """
    from ..control.loop import FeedbackLoop
    from ..models.modal import modes_with_rows, takes_rows

    if not takes_rows(model):
        return None, "the model has no row-only all-mode solver"
    why = []
    if dists:
        why.append("disturbances (their load patterns)")
    if gravity:
        why.append("gravity=True (a distributed load)")
    if actuator_model is not None:
        why.append("an actuator model")
    if sensor_noise:
        why.append("sensor noise")
    from .initial import static_load

    load = static_load(model, ic)
    if load is None:
        why.append(f"the initial state {ic.label!r} (not rest or the static deflection "
                   "under a point force)")
    loop = None
    if controller is not None:
        if hasattr(controller, "A") and not isinstance(controller, FeedbackLoop):
            why.append("a StateSpace controller")
        elif isinstance(controller, FeedbackLoop):
            loop = controller
        else:
            try:
                loop = FeedbackLoop(model, controller,
                                    actuator=explicit["actuator"] or 1,
                                    sensor=explicit["sensor"],
                                    quantity=explicit["quantity"] or "velocity",
                                    sample_time=explicit["sample_time"],
                                    delay_samples=explicit["delay_samples"] or 0)
            except (TypeError, ValueError):
                return None, "the controller is resolved by the complete-modes path"
        if loop is not None and (getattr(loop, "is_mimo", False)
                                 or getattr(loop, "has_transducers", False)
                                 or getattr(loop, "on_plant", False)
                                 or loop.is_sampled or loop.n_modes is not None):
            why.append("a MIMO, transducer, sampled or truncated loop")
            loop = None
    if why:
        return None, "; ".join(why)
    dofs = set()
    if load is not None and np.any(load):
        dofs.update(np.flatnonzero(load).tolist())
    tip_node = int(model.dof_map.nodes[model.tip_dof])
    nodes = () if nodes is None else tuple(sorted(set(nodes) | {tip_node}))
    for n in nodes or (tip_node,):
        dofs.add(int(model.dof(n)))
    if loop is not None:
        from .._validation import check_node

        for n in (loop.actuator_node, loop.sensor_node):
            check_node("node", n, model.n_nodes)
            dofs.add(int(model.dof(n)))
    dofs = np.array(sorted(dofs), dtype=np.intp)
    modes = modes_with_rows(model, None, dofs)
    if modes.complete:
        return None, AT_HAND
    kernel = sec = None
    if loop is not None:
        from ._inputs import check_loop_settings

        check_loop_settings(loop, explicit)
        if loop.model is not model and loop.model != model:
            raise ValueError("the FeedbackLoop was built on a different model than the one "
                             "simulated")
        from ..control.secular import secular_problem

        kernel = loop.algebra()                  # the SISO loop's kernel (public accessor)
        sec, reason = secular_problem(kernel)
        if sec is None:
            return None, f"the loop has no secular problem ({reason})"
        if sec.n_controller:
            return None, "a dynamic controller (controller states)"
        if not np.allclose(sec.omega, modes.omega, rtol=1e-12, atol=0.0):
            return None, "the loop's modes differ from the simulation's"
    return RowPlan(model, loop, kernel, sec, dofs, load, nodes, tip_node), ""


def _modal_sums(s, own, sec, N0, N1, k0, k1):
    """Bulk modal sums of the residues at the roots ``s`` (their own modes ``own``
    left out): ``S = sum_k T_k (N0_k + s N1_k)`` (r, c) and for the feedback
    columns ``k0, k1`` (m,) also ``Sk = sum_k T_k (k0_k + s k1_k)`` and its
    derivative ``dSk`` (r,), ``T_k = 1 / ((s - l_k+)(s - l_k-))``: the secular
    problem's blocked sums with these numerators (real roots in real arithmetic:
    :func:`beamavc.control.secular.modal_sums_real`).
    """
    from ..control.secular import modal_sums_complex, modal_sums_real

    nc = N0.shape[1]
    B = np.column_stack([N0, k0, N1, k1])          # columns: N0 | k0 | N1 | k1
    with np.errstate(divide="ignore", invalid="ignore"):   # the own mode's 1/0, dropped
        if np.isrealobj(s):
            TB, TdB = modal_sums_real(sec, s, own, B)
        else:
            TB, TdB = modal_sums_complex(sec, s, own, B.astype(complex))
    A0, A1 = TB[:, :nc + 1], TB[:, nc + 1:]
    S = A0[:, :nc] + s[:, None] * A1[:, :nc]
    Sk = A0[:, nc] + s * A1[:, nc]
    # d/ds sum T_k (k0 + s k1) = sum T_k k1 + T_k' (k0 + s k1)
    dSk = A1[:, nc] + TdB[:, nc] + s * TdB[:, 2 * nc + 1]
    return S, Sk, dSk


def _residues(sec, mu, oidx, real, rows, b, kq, kv, w, zeta, q0, qd0):
    """Residues (r, p) of the output rows at the closed-loop roots ``mu`` (origins
    ``oidx``; ``real``: the real ones, done in real arithmetic), Sherman-Morrison:
    ``r = (delta c R b)(delta k R x0) / (delta^2 F'(mu))``, ``F = 1 - k^T R b``,
    every factor pole-free about the root's origin (own mode's term in closed form).
    """
    Nb0 = np.column_stack([cq * b for _, cq, _ in rows])        # c R b numerators
    Nb1 = np.column_stack([cv * b for _, _, cv in rows])
    x0n0 = kq * (2 * zeta * w * q0 + qd0) - kv * w ** 2 * q0     # k R x0 numerators
    x0n1 = kq * q0 + kv * qd0
    kb0, kb1 = kq * b, kv * b                                    # k R b numerators
    N0 = np.column_stack([Nb0, x0n0])
    N1 = np.column_stack([Nb1, x0n1])
    out = np.empty((mu.size, Nb0.shape[1]), complex)
    md = sec.omode[oidx]
    o = sec.origin[oidx]
    partner = sec.partner[oidx]
    for part, is_real in ((np.flatnonzero(real), True), (np.flatnonzero(~real), False)):
        if not part.size:
            continue
        s = mu[part].real if is_real else mu[part]
        S, Sk, dSk = _modal_sums(s, md[part], sec, N0, N1, kb0, kb1)
        sc = mu[part] if np.iscomplexobj(s) else s.astype(complex)
        d = sc - o[part]                                         # delta (no cancellation:
        own = md[part]                                           # o is the nearest pole)
        q = 1.0 / (sc - partner[part])
        num = (N0[own] + sc[:, None] * N1[own]) * q[:, None]     # own terms x delta
        a = d[:, None] * S + num
        cRb, kRx0 = a[:, :-1], a[:, -1]
        Nk = kb0[own] + sc * kb1[own]
        # delta^2 F'(s) = -delta^2 dSk - (delta k1/(s-p) - Nk/(s-p) - delta Nk/(s-p)^2)
        dF = -(d * d) * dSk - (d * kb1[own] * q - Nk * q - d * Nk * q * q)
        res = cRb * (kRx0 / dF)[:, None]
        out[part] = res.real if is_real else res
    return out


def solve(rp, t, h, limit):
    """The response of the plan ``rp`` on ``t`` (step h): (trajectory of the outputs,
    their names -> row indices, poles, growth, method, diverged, metadata).

    The outputs are state rows ``(cq, cv)`` on ``[q, q']`` of the modal plant; with
    static feedback the force is ``u = k^T x`` and an acceleration row is
    ``[-w^2 phi, -2 zeta w phi] + (phi . b) k``.
    """
    model = rp.model
    modes = model.modes(None, dofs=rp.dofs)          # the cached row-only solve
    w = np.asarray(modes.omega, dtype=float)
    zeta = np.asarray(model.damping_ratios(modes), dtype=float)
    m = w.size
    q0 = modes.project(rp.load) / w ** 2              # V^T M K^-1 f = V^T f / w^2
    qd0 = np.zeros(m)
    recorded = rp.nodes or (rp.tip_node,)
    node_rows = {n: modes.rows([model.dof(n)])[0] for n in recorded}
    zero = np.zeros(m)
    rows = []                          # (name, cq, cv)
    for n in recorded:
        rows.append((("displacement", n), node_rows[n], zero))
    for n in recorded:
        rows.append((("velocity", n), zero, node_rows[n]))
    K = t.size
    meta = {}
    if rp.loop is None:
        b = np.zeros(m)
        kq = kv = np.zeros(m)
        for n in recorded:
            rows.append((("acceleration", n), -node_rows[n] * w ** 2,
                         -node_rows[n] * (2 * zeta * w)))
        from ._eigen import open_loop_eig

        mu, _, _, _, cond = open_loop_eig(w, zeta)
        if not np.isfinite(cond):
            raise RowsUnavailable("a critically damped or rigid-body mode (a double pole)")
        # per kept pole l of mode n (partner l'): residue (cq + cv l)(q0 l' - q0') / (l' - l)
        # in closed form: no eigenvector matrix, so no condition limit (the 2 x 2 blocks of
        # heavily overdamped modes are ill-conditioned, their residues are not)
        under = zeta < 1.0
        counts = np.where(under, 1, 2)
        mode = np.repeat(np.arange(m), counts)
        weight = np.where(under[mode], 2.0, 1.0)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])[~under]
        partner = np.conj(mu)
        partner[first], partner[first + 1] = mu[first + 1], mu[first]
        lx = (q0[mode] * partner - qd0[mode]) / (partner - mu)
        resid = np.column_stack([(cq[mode] + cv[mode] * mu) * lx for _, cq, cv in rows])
        meta["eigen_path"] = "open loop: closed form per mode (row-only modes)"
        method = "modal (open loop, closed form per mode, row-only modes)"
    else:
        kern, sec = rp.algebra, rp.sec
        g = float(rp.loop.gain)
        b = np.asarray(kern.b, dtype=float)
        Kr = np.asarray(sec.Df, dtype=float) + g * np.asarray(sec.Dv, dtype=float)
        C = np.asarray(kern.C, dtype=float)
        D = np.asarray(kern.D, dtype=float)[:, 0]
        den = 1.0 + float(Kr @ D)
        if den == 0.0:
            raise ValueError("the loop's feedthrough makes 1 + K D = 0 (an algebraic loop "
                             "without a solution)")
        kvec = -(Kr @ C) / den                        # u = k^T x
        kq, kv = kvec[:m], kvec[m:]
        for n in recorded:
            pb = float(node_rows[n] @ b)
            rows.append((("acceleration", n), -node_rows[n] * w ** 2 + pb * kq,
                         -node_rows[n] * (2 * zeta * w) + pb * kv))
        rows.append((("force",), kq, kv))
        for j in range(C.shape[0]):                   # the signals the controller reads
            srow = C[j] + D[j] * kvec
            rows.append((("sensor", j), srow[:m], srow[m:]))
        roots = sec.poles(g)
        if roots is None:
            raise RowsUnavailable(f"the closed-loop poles at gain {g:g} not certified by "
                                  "the secular equation")
        delta, oidx = roots
        mu_all = sec.roots(delta, oidx)
        split = conjugate_halves(mu_all)
        if split is None or np.any(delta == 0):
            raise RowsUnavailable("a closed-loop pole on an open-loop pole (an uncoupled "
                                  "mode) or unpaired complex poles")
        keep, weight = split
        delta, oidx = delta[keep], oidx[keep]
        mu = sec.roots(delta, oidx)
        # a pole whose exp(mu h) underflows to 0 adds nothing after t = 0 (the exact
        # initial state): its residue is not needed
        live = np.exp(mu * h) != 0
        resid = np.zeros((mu.size, len(rows)), complex)
        resid[live] = _residues(sec, mu[live], oidx[live], weight[live] == 1.0, rows, b, kq,
                                kv, w, zeta, q0, qd0)
        if not np.all(np.isfinite(resid)):
            raise RowsUnavailable("a closed-loop residue not finite (a double pole)")
        mu = np.where(weight == 1.0, mu.real + 0j, mu)
        meta["eigen_path"] = ("rank-one loop on row-only modes: poles from the secular "
                              "equation (control.secular), residues from the rows, O(N^2)")
        method = "modal (secular-equation poles, residues from the mode-shape rows)"
    # the command equals the force (no actuator lag on this path)
    names = {name: i for i, (name, _, _) in enumerate(rows)}
    start = np.array([cq @ q0 + cv @ qd0 for _, cq, cv in rows])    # c x0: y(0) exactly
    if rp.loop is None:
        names[("force",)] = None
    growth = stability.growth_rate(mu)
    unstable = stability.is_growing(growth, mu)
    K_run = eng.growth_horizon(growth * h, K) if unstable else K
    # terms below eps^2 of the sum of their row's moduli from the first step on (every
    # sample after t = 0) are dropped: far below the sum's rounding (~ eps sum |r|)
    z = np.exp(mu * h)
    big = np.abs(resid) * np.abs(z)[:, None] > EPS ** 2 * np.sum(np.abs(resid), axis=0)
    use = np.any(big, axis=1)
    traj = eng.FreeTrajectory(z[use], resid[use].T, np.ones(int(use.sum())), weight[use],
                              K_run)
    diverged = False
    if unstable:
        disp = [names[("displacement", n)] for n in recorded]
        sel = np.zeros((len(disp), len(rows)))
        sel[np.arange(len(disp)), disp] = 1.0
        y = traj.apply(sel)
        over = np.flatnonzero(np.max(np.abs(y), axis=1) > limit)
        n_keep = int(over[0]) + 1 if over.size else K_run
        if n_keep < traj.n_samples:
            traj = eng.Truncated(traj, n_keep)
        diverged = traj.n_samples < K
    poles = np.concatenate([mu, np.conj(mu[weight == 2.0])])
    meta["n_states"] = 2 * m
    meta["poles_max_real_per_s"] = growth
    meta["row_only_nodes"] = list(recorded)
    return traj, names, start, poles, growth, unstable, method, diverged, meta


class RowSource:
    """Outputs of a row-only solution on demand (the ``_source`` of the result).

    ``complete``: a callable giving the complete-modes record of the same run,
    used on first read of what needs every row (up to
    :data:`COMPLETE_ON_DEMAND_MAX` degrees of freedom; beyond, a one-line
    ValueError).
    """

    def __init__(self, traj, names, start, nodes, tip_node, n_dof, complete):
        self.traj, self.names, self.start = traj, names, start
        self.n_rows = start.size
        self.nodes, self.tip_node = tuple(nodes), tip_node
        self.n_dof, self.complete = int(n_dof), complete
        self.K = traj.n_samples
        self._full = None

    def _rows(self, keys):
        sel = np.zeros((len(keys), self.n_rows))
        idx = [self.names[k] for k in keys]
        sel[np.arange(len(keys)), idx] = 1.0
        y = self.traj.apply(sel)
        y[0] = self.start[idx]          # t = 0: the initial state itself (c x0, exact)
        return y

    def tip_velocity(self):
        return self._rows([("velocity", self.tip_node)])[:, 0]

    def get(self, name):
        if name == "tip_displacement":
            return self._rows([("displacement", self.tip_node)])[:, 0]
        if name in ("displacement", "velocity", "acceleration") and self.nodes:
            return self._rows([(name, n) for n in self.nodes])
        if name in ("force", "command"):
            if self.names[("force",)] is None:
                return np.zeros(self.K)
            return self._rows([("force",)])[:, 0]
        if name == "sensor":
            keys = sorted(k for k in self.names if k[0] == "sensor")
            if not keys:
                return np.zeros((self.K, 0))
            val = self._rows(keys)
            return val[:, 0] if len(keys) == 1 else val
        what = {"kinetic": "the kinetic energy", "potential": "the potential energy",
                "dissipated": "the dissipated energy", "supplied": "the supplied energy",
                "disturbance_work": "the disturbance work",
                "displacement": "every node's displacement",
                "velocity": "every node's velocity",
                "acceleration": "every node's acceleration"}.get(name, name)
        if self.n_dof > COMPLETE_ON_DEMAND_MAX or self.complete is None:
            raise ValueError(ROW_ONLY_UNAVAILABLE.format(what=what, n=self.n_dof))
        if self._full is None:
            self._full = self.complete()
        full = self._full
        attr = {"displacement": "displacements", "velocity": "velocities",
                "acceleration": "accelerations", "kinetic": "kinetic_energy",
                "potential": "potential_energy", "dissipated": "dissipated_energy",
                "supplied": "supplied_energy", "disturbance_work": "disturbance_work"}[name]
        return np.asarray(getattr(full, attr))[:self.K]


def simulate_rows(model, controller, ic, dists, gravity, actuator_model, sensor_noise,
                  nodes, t, limit, explicit, simulate):
    """``(SimulationResult, '')`` on row-only modes when :func:`plan` allows it, else
    ``(None, reason)`` (the complete-modes path runs); ``simulate``: the caller, to
    rerun on the complete modes what needs every row."""
    from .._memory import check_memory, estimate_record
    from .result import SimulationResult

    rp, why = plan(model, controller, ic, dists, gravity, actuator_model, sensor_noise,
                   nodes, explicit)
    if rp is not None:
        check_memory(f"a simulation record of {t.size} samples",
                     estimate_record(t.size, 3 * len(rp.nodes) + 8),
                     "shorten the duration or lower the sample rate")
        h = float(t[1] - t[0])
        try:
            out = solve(rp, t, h, limit)
        except RowsUnavailable as exc:
            rp, why = None, str(exc)
    if rp is None:
        from ..models.modal import BANDED_LIMIT, modes_with_rows, takes_rows

        if why != AT_HAND and takes_rows(model) and model.n_dof > BANDED_LIMIT:
            from .._memory import ResourceError, estimate_dense_eigen

            # the complete shapes of a large model: say what needs them if they do not fit
            try:
                check_memory(f"the complete mode shapes (a dense eigen-solve of "
                             f"{model.n_dof} degrees of freedom)",
                             estimate_dense_eigen(model.n_dof),
                             f"they are needed for {why}; without that the simulation "
                             "takes the row-only path (O(N^2))")
            except ResourceError:
                if not modes_with_rows(model, None, [model.tip_dof]).complete:
                    raise                                # (not already computed)
        return None, why
    traj, names, start, poles, growth, unstable, method, diverged, meta = out

    def complete():
        """The same run on the complete modes (what needs every row, on first read)."""
        model.modes()                 # the complete shapes: simulate takes their path
        return simulate(model, (t.size - 1) * h, 1.0 / h, initial=ic, controller=controller,
                        displacement_limit=limit, **explicit)

    n = traj.n_samples
    loop = rp.loop
    meta = {"loop": "open" if loop is None else "continuous", "sample_rate_hz": 1 / h,
            **meta, "tip_node": rp.tip_node}
    return SimulationResult(
        time_s=t[:n], method=method, stable=not unstable, growth_rate_per_s=growth,
        diverged=diverged, stop_time_s=float(t[n - 1]) if diverged else None,
        actuator_node=None if loop is None else int(loop.actuator_node),
        sensor_node=None if loop is None else int(loop.sensor_node),
        sensor_type=None if loop is None else loop.quantity,
        initial=ic, metadata=meta, poles=poles, nodes=rp.nodes,
        _source=RowSource(traj, names, start, rp.nodes, rp.tip_node, model.n_dof,
                          complete)), ""
