"""A small independent log writer for the tests: its own unicycle, Python's csv module.

Nothing of drmpc is imported: the robot is simulated here from the paper's model written out
again (``u1 = r/2 (v_l + v_r + e1)``, ``u2 = r/(2R) (v_l - v_r + e2)``, ``x+ = x + h cos(theta)
u1``, ``y+ = y + h sin(theta) u1``, ``theta+ = theta - h u2``), on a road whose parameter
``e`` switches at ``t_switch``, without noise; the log is written with :mod:`csv`.
"""

from __future__ import annotations

import csv
import math

R_WHEEL = 0.15
R_AXLE = 0.4
H = 1e-3


def wheel_speeds(t: float) -> tuple[float, float]:
    """Wheel speeds of the drive at time t (rad/s): forward, weaving left and right."""
    s = 3.0 * math.sin(2 * math.pi * t / 1.5)
    return 8.0 + s, 8.0 - s


def simulate(seconds: float, e_before=(0.0, 0.0), e_after=(4.0, 0.0), t_switch=1.5,
             h: float = H) -> list[tuple[float, ...]]:
    """Rows ``(t, x, y, theta, v_left, v_right)`` at every step ``h``."""
    rows = []
    x = y = th = 0.0
    n = int(round(seconds / h))
    for k in range(n + 1):
        t = k * h
        vl, vr = wheel_speeds(t)
        rows.append((t, x, y, th, vl, vr))
        e1, e2 = e_before if t < t_switch else e_after
        u1 = 0.5 * R_WHEEL * (vl + vr + e1)
        u2 = 0.5 * R_WHEEL / R_AXLE * (vl - vr + e2)
        x, y, th = x + h * math.cos(th) * u1, y + h * math.sin(th) * u1, th - h * u2
    return rows


def write_csv(path, rows, body: bool = False) -> None:
    """Write the rows; ``body``: the commands as ``v`` (m/s), ``omega`` (rad/s, CCW)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        if body:
            w.writerow(["t", "x", "y", "theta", "v", "omega", "note"])
            for t, x, y, th, vl, vr in rows:
                w.writerow([repr(t), repr(x), repr(y), repr(th),
                            repr(0.5 * R_WHEEL * (vl + vr)),
                            repr(0.5 * R_WHEEL / R_AXLE * (vr - vl)), "ok"])
        else:
            w.writerow(["t", "x", "y", "theta", "v_left", "v_right"])
            for row in rows:
                w.writerow([repr(v) for v in row])


ROBOT_TOML = f"""\
[robot]
r = {R_WHEEL}
R = {R_AXLE}

[timing]
h = {H}
mpc_period = 0.05

[learner]
T0 = 300
sigma = 5e-4
"""
