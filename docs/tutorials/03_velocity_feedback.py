"""# 3. Velocity feedback: stability margin and vibration decay

The controller of eq. 23 with a velocity sensor is a pure gain,
F_1 = -T_D v_N (Table 3). We find the largest stable T_D (the paper: "slightly
greater than 7") and simulate the release from the static deflection under a
10 N tip force (eq. 26, Fig. 7) with and without control.
"""

# %%
# ## The closed loop
# With x' = A x + B F and v_N = C x, feedback F = -T_D v_N gives
# A_cl = A - T_D B C.
import numpy as np
import scipy.linalg as sla

from beamavc import LumpedBeam
from beamavc.guards import is_stable
from beamavc.statespace import plant

model = LumpedBeam()
sys = plant(model, 1, 5, "velocity")


def closed_loop(td):
    return sys.A - td * sys.B @ sys.C


for td in (0.0, 2.0, 7.0, 9.0):
    poles = np.linalg.eigvals(closed_loop(td))
    print(f"T_D = {td:4.1f} N s/m: max Re(p) = {poles.real.max():9.3f} 1/s, "
          f"{'stable' if is_stable(poles) else 'UNSTABLE'}")

# %%
# ## The stability margin by bisection
lo, hi = 7.0, 9.0
for _ in range(50):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if is_stable(np.linalg.eigvals(closed_loop(mid))) else (lo, mid)
print(f"critical gain T_D = {lo:.4f} N s/m")
assert 7.0 < lo < 9.0

# %%
# ## Release from a static deflection (eq. 26)
# The initial state: y0 = K^-1 F with a -10 N tip force, at rest. In modal
# coordinates q0 = V^T M y0. The response is exact: x(t) = expm(A_cl t) x0.
y0 = model.static_deflection(model.point_load(5, -10.0))
V = sys.modes.shapes
q0 = V.T @ (model.mass_matrix @ y0)
x0 = np.concatenate([q0, np.zeros_like(q0)])
Cy = np.hstack([V[4], np.zeros(5)])           # tip displacement from modal states
dt, steps = 1e-3, 2000
for td in (0.0, 7.0):
    Phi = sla.expm(closed_loop(td) * dt)
    x, peak_late = x0.copy(), 0.0
    for k in range(steps):
        x = Phi @ x
        if k * dt > 1.5:
            peak_late = max(peak_late, abs(Cy @ x))
    print(f"T_D = {td:3.1f}: tip amplitude after 1.5 s = {1e3 * peak_late:.4f} mm "
          f"(start {1e3 * y0[-1]:.3f} mm)")
