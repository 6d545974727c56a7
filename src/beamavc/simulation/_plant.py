"""Plant assembly of the time simulation (package-internal).

:class:`PlantSystem` is the extended plant in modal coordinates (modes,
actuator lag, disturbance channels, sensor rows, physical output maps);
:func:`close_continuous` and :func:`close_sampled` close it with the
controller through THE closed-loop assembly
(:func:`beamavc.control.closed_loop.assemble_closed_loop`, ``u = w - K y``;
the simulation's controllers carry the feedback sign, so ``K = -ctrl``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..control.closed_loop import assemble_closed_loop

__all__ = ["LazyMaps", "PlantSystem", "close_continuous", "close_sampled"]


class LazyMaps(Mapping):
    """A read-only mapping whose values are built by their callables on first use."""

    def __init__(self, builders):
        self._builders = dict(builders)
        self._values = {}

    def __getitem__(self, name):
        if name not in self._values:
            self._values[name] = self._builders[name]()
        return self._values[name]

    def __iter__(self):
        return iter(self._builders)

    def __len__(self):
        return len(self._builders)


class PlantSystem:
    """The extended plant in modal coordinates (internal).

    States x = [q (m), q' (m), Fa (1 if the actuator has a lag)]; input Fc
    (the actuator command); exogenous force channels w (load patterns times
    signals); outputs as (Cx, Du, Dw) maps.
    """

    def __init__(self, model, loop, dists, t, ic, tau, gravity):
        from ..models.modal import require_complete

        modes = model.modes()
        self.model, self.modes, self.ic = model, modes, ic
        V, w = require_complete(modes, "a simulation (loads and initial states on every "
                                       "degree of freedom)"), modes.omega
        zeta = model.damping_ratios(modes)
        m = w.size
        self.m, self.V, self.w, self.zeta = m, V, w, zeta
        # physical outputs are the node displacements (rows of V at the nodes' dofs:
        # all rows for the lumped model, the w rows for the FE model)
        # (a node whose deflection a support fixes, e.g. a pinned end, has a zero row)
        Vn = np.zeros((model.n_nodes, m))
        for n in range(1, model.n_nodes + 1):
            try:
                Vn[n - 1] = V[model.dof(n), :]
            except ValueError:
                pass
        self.Vn = Vn
        self.tau = float(tau)
        lag = self.tau > 0.0
        nx = 2 * m + (1 if lag else 0)
        self.nx = nx
        A = np.zeros((nx, nx))
        A[:m, m:2 * m] = np.eye(m)
        A[m:2 * m, :m] = -np.diag(w ** 2)
        A[m:2 * m, m:2 * m] = -np.diag(2 * zeta * w)
        if getattr(loop, "input_vector", None) is not None:     # transducers, MIMO loops
            Vq = V.T @ loop.input_vector
        else:
            Vq = V[model.dof(loop.actuator), :] if loop.actuator is not None else np.zeros(m)
        self.Vq = Vq                          # (m,), or (m, na) for several actuators
        Vq2 = Vq.reshape(m, -1)
        na = Vq2.shape[1]
        self.n_inputs = na
        if lag and na != 1:
            raise ValueError(f"an actuator model applies to one actuator; the loop has {na}")
        Bu = np.zeros((nx, na))
        Cf = np.zeros((na, nx))
        Df = np.zeros((na, na))
        if lag:
            A[m:2 * m, -1] = Vq
            A[-1, -1] = -1.0 / self.tau
            Bu[-1, 0] = 1.0 / self.tau
            Cf[0, -1] = 1.0
        else:
            Bu[m:2 * m, :] = Vq2
            Df[:] = np.eye(na)
        self.A, self.Bu, self.Cf, self.Df = A, Bu, Cf, Df
        # exogenous force channels (impulses handled as jumps)
        chans = [d for d in dists if d.hold != "impulse"]
        self.impulses = [d for d in dists if d.hold == "impulse"]
        P = np.column_stack([d.pattern(model) for d in chans]) if chans else np.zeros((m, 0))
        self.P = P
        self.W = np.column_stack([d.signal(t) for d in chans]) if chans else \
            np.zeros((t.size, 0))
        self.w_foh = np.array([d.hold == "foh" for d in chans], dtype=bool)
        Bw = np.zeros((nx, P.shape[1]))
        Bw[m:2 * m, :] = V.T @ P
        self.Bw = Bw
        # initial state (modal), with the gravity equilibrium if asked
        y0, v0 = np.array(ic.displacement), np.array(ic.velocity)
        # metadata of the static equilibrium the motion is about (gravity=True)
        self.equilibrium_meta = {}
        if gravity:
            y_eq = model.static_deflection(model.gravity_load())
            y0 = y0 + y_eq
            self.equilibrium_meta = {
                "equilibrium_tip_displacement_m": float(y_eq[model.tip_dof]),
                "equilibrium": "static deflection under the beam's weight (gravity=True)"}
        M = model.mass_matrix
        x0 = np.zeros(nx)
        x0[:m] = V.T @ (M @ y0)
        x0[m:2 * m] = V.T @ (M @ v0)
        self.x0 = x0
        # sensor rows on the extended state
        p = loop.Cs.shape[0]
        Cs = np.zeros((p, nx))
        Cs[:, :2 * m] = loop.Cs
        Ds = np.asarray(loop.Ds, dtype=float).reshape(p, na)
        # a row with feedthrough is an acceleration: Vr q'' also feels w directly
        Vr = -loop.Cs[:, :m] / (w ** 2)[None, :]
        acc = np.any(np.abs(Ds) > 0, axis=1)
        Dsw = np.zeros((p, P.shape[1]))
        if np.any(acc):
            Dsw[acc] = Vr[acc] @ V.T @ P
        # the force on the beam is Cf x + Df Fc
        self.Cs = Cs + Ds @ Cf
        self.Dsu = Ds @ Df
        self.Dsw = Dsw
        self.p = p
        # physical output maps on (x, Fc, w)
        Z = np.zeros
        nw = P.shape[1]
        nn = Vn.shape[0]
        Dacc = (Vn @ Vq2) @ Df

        def acceleration():
            Cacc = np.zeros((nn, nx))                 # Vn [-diag(w^2), -diag(2 zeta w)]
            Cacc[:, :m] = Vn * -(w ** 2)[None, :]
            Cacc[:, m:2 * m] = Vn * -(2 * zeta * w)[None, :]
            Cacc += (Vn @ Vq2) @ Cf
            return Cacc, Dacc, Vn @ V.T @ P

        # built on first use (each is an N x 2N array at large N)
        self.maps = LazyMaps({
            "displacement": lambda: (np.hstack([Vn, Z((nn, nx - m))]), Z((nn, na)),
                                     Z((nn, nw))),
            "velocity": lambda: (np.hstack([Z((nn, m)), Vn, Z((nn, nx - 2 * m))]),
                                 Z((nn, na)), Z((nn, nw))),
            "acceleration": acceleration,
            "force": lambda: (Cf, Df, Z((na, nw))),
            "command": lambda: (Z((na, nx)), np.eye(na), Z((na, nw))),
            "sensor": lambda: (self.Cs, self.Dsu, self.Dsw),
        })
        self.Sq = np.hstack([np.eye(m), Z((m, nx - m))])
        self.Sqd = np.hstack([Z((m, m)), np.eye(m), Z((m, nx - 2 * m))])

    def impulse_jumps(self, n_samples, h):
        """{sample index: jump of x} for the impulses."""
        jumps = {}
        for d in self.impulses:
            k = round(d.time / h)
            if k >= n_samples:
                continue
            dx = np.zeros(self.nx)
            dx[self.m:2 * self.m] = self.V.T @ self.model.point_load(d.node, d.magnitude)
            jumps[k] = jumps.get(k, 0) + dx
        return jumps


def _controller(ctrl, p):
    """(A, B, C, D) of K = -ctrl (the simulation's controllers include the feedback sign)."""
    na = 1 if ctrl is None else np.atleast_2d(np.asarray(ctrl.D)).shape[0]
    if ctrl is None:
        return np.zeros((0, 0)), np.zeros((0, p)), np.zeros((na, 0)), np.zeros((na, p))
    Bc = np.asarray(ctrl.B, dtype=float)
    nc = Bc.shape[0]
    Ac = np.asarray(ctrl.A, dtype=float).reshape(nc, nc)
    Cc = np.asarray(ctrl.C, dtype=float).reshape(na, nc)
    Dc = np.asarray(ctrl.D, dtype=float).reshape(na, p)
    return Ac, Bc.reshape(nc, p), -Cc, -Dc


def close_continuous(sys, ctrl, noise_cols):
    """Closed loop z = [x; xc], e = [w; n]: A_cl, B_e, maps (Cz, De), padded Sq, Sqd,
    nc and the feedback factors (Bu, Kz) with ``A_cl = A_0 + Bu Kz``."""
    p = sys.p
    nw = sys.Bw.shape[1]
    nn = noise_cols
    K = _controller(ctrl, p)
    nc = K[0].shape[0]
    cl = assemble_closed_loop((sys.A, sys.Bu, sys.Cs, sys.Dsu), K,
                              disturbance=(sys.Bw, sys.Dsw), noise=nn > 0)
    ext = slice(cl.inputs["d"].start, cl.inputs["n"].stop)     # [w_dist; n]
    Acl, Be = cl.A, cl.B[:, ext]
    Cu, Du = cl.rows("u")
    Kz = Cu

    def closed(name):
        # an output z = Cx x + Du u + Dw d of the plant, with u the loop's own u rows
        # (the same algebra as assemble_closed_loop's extra outputs)
        Cx, Dzu, Dw = sys.maps[name]
        k = Cx.shape[0]
        Cz = np.hstack([Cx, np.zeros((k, nc))]) + Dzu @ Cu
        De = np.hstack([Dw, np.zeros((k, nn))]) + Dzu @ Du[:, ext]
        if name == "sensor" and nn:
            De[:, nw:] += np.eye(nn)
        return Cz, De

    maps = LazyMaps({name: (lambda name=name: closed(name)) for name in sys.maps})
    pad = np.zeros((sys.Sq.shape[0], nc))
    Bu = np.vstack([sys.Bu, K[1] @ sys.Dsu])
    return Acl, Be, maps, np.hstack([sys.Sq, pad]), np.hstack([sys.Sqd, pad]), nc, (Bu, Kz)


def close_sampled(sys, ctrl, delay):
    """The sampled loop at the controller period Ts (exact ZOH plant).

    States zeta = [x (nx), xc (nc), delay line (d)]; the input r is what the
    controller reads besides the fed-back plant (free response, disturbances,
    noise: it enters where sensor noise does). The sensor sample sees the
    force held from t_k on (the ZOH plant's feedthrough), so with d = 0 the
    loop is algebraic and solved once. Returns ``(Psi, Om, Fz, Fr)``:
    ``zeta+ = Psi zeta + Om r`` and the actuator command ``F = Fz zeta + Fr r``.
    """
    from ..lti.discretise import zoh

    Ts = float(ctrl.dt)
    Phi, Gu = zoh(sys.A, sys.Bu, Ts)
    cl = assemble_closed_loop((Phi, Gu, sys.Cs, sys.Dsu), _controller(ctrl, sys.p),
                              sample_time=Ts, delay_samples=delay, noise=True)
    n = cl.inputs["n"]
    Cu, Du = cl.rows("u")
    return cl.A, cl.B[:, n], Cu, Du[:, n]
