"""The LIPFM capture limit of a standing robot (ankle + hip, no step): the largest constant push of
a given duration after which the DCM can still be brought to rest inside the double support.

One axis, exact zero-order-hold DCM dynamics per tick dt (the walker's LIPFM):
    xi_{k+1} = p_k + e^{omega dt} (xi_k - p_k),   p_k = z_k + J alpha_k / (m g) - F s_k / (m omega^2)
with the ZMP z_k in the support interval [lo, hi] (relative to the standing COM), the flywheel
acceleration alpha_k in [-a_max, a_max], its angle in [theta_min, theta_max] and rate within
+-v_max (exact double integrator per tick), s_k the share of tick k inside the push. Capturable iff
at the end of the horizon xi_N is in [lo, hi] and the flywheel is at rest; the largest F is a linear
program (scipy.optimize.linprog, HiGHS).
"""
from __future__ import annotations

import numpy as np


def standing_capture_limit(mass: float, com_height: float, inertia: float, zmp_lo: float, zmp_hi: float,
                           accel_max: float, angle_min: float, angle_max: float, velocity_max: float,
                           push_duration: float = 0.05, horizon: float = 3.0, dt: float = 0.005,
                           gravity: float = 9.81) -> float:
    """The largest push [N] towards +axis (zmp_lo < 0 < zmp_hi relative to the standing COM)."""
    from scipy.optimize import linprog

    n = int(round(horizon / dt))
    omega = np.sqrt(gravity / com_height)
    e = np.exp(omega * dt)
    share = np.clip((push_duration - dt * np.arange(n)) / dt, 0.0, 1.0)
    # xi_N = sum_k w_k p_k with w_k = e^{N-1-k} (1 - e)  (xi_0 = 0)
    w = (1.0 - e) * e ** (n - 1 - np.arange(n))
    gain = inertia / (mass * gravity)
    # variables: z (n), alpha (n), F
    nvar = 2 * n + 1
    rows, lo_b, hi_b = [], [], []
    row = np.zeros(nvar)
    row[:n], row[n:2 * n], row[-1] = w, w * gain, -np.sum(w * share) / (mass * omega ** 2)
    rows.append(row)
    lo_b.append(zmp_lo)
    hi_b.append(zmp_hi)
    # flywheel rate theta'_k = dt sum_{j<k} alpha_j ; angle theta_k = sum_{j<k} dt^2 (k - j - 1/2) alpha_j
    k = np.arange(1, n + 1)[:, None]
    j = np.arange(n)[None, :]
    rate = np.where(j < k, dt, 0.0)
    angle = np.where(j < k, dt * dt * (k - j - 0.5), 0.0)
    for mat, lo, hi in ((rate, -velocity_max, velocity_max), (angle, angle_min, angle_max)):
        block = np.zeros((n, nvar))
        block[:, n:2 * n] = mat
        rows.extend(block)
        lo_b.extend([lo] * n)
        hi_b.extend([hi] * n)
    rest = np.zeros(nvar)
    rest[n:2 * n] = dt  # flywheel at rest at the end
    A = np.array(rows)
    A_ub = np.vstack([A, -A])
    b_ub = np.r_[hi_b, -np.array(lo_b)]
    c = np.zeros(nvar)
    c[-1] = -1.0
    bounds = [(zmp_lo, zmp_hi)] * n + [(-accel_max, accel_max)] * n + [(0.0, None)]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=rest[None, :], b_eq=[0.0], bounds=bounds, method="highs")
    if not res.success:
        raise RuntimeError(f"capture-limit LP failed: {res.message}")
    return float(res.x[-1])
