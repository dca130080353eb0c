"""An independent integration of the plant's equations with scipy, for checking the FMU.

The equations are written out again by hand from the Modelica sources (fmus/TeaPlucking), so a slip in the
flattening, the explicit solve, the generated C or the RK4 layer shows up as a disagreement. The petiole's arc
functions are evaluated here in closed form (the Modelica model uses their Taylor series), which also checks
the series.
"""

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["arc_functions", "no_shear_pose", "reference_run"]


def arc_functions(theta):
    """The pure-bending arc's functions of the tip rotation, in closed form.

    Parameters
    ----------
    theta : float
        Rotation of the tip relative to the base (rad).

    Returns
    -------
    tuple of 4 float
        ``A = (1 - cos θ)/θ``, ``B = sin θ/θ`` (the arc tip at ``L (-A, B)``), ``P`` (lateral compliance at fixed
        tip rotation, in units of L³/EI) and ``b`` (its moment coupling, in units of L; also dA/dθ).
    """
    t = float(theta)
    if abs(t) < 1e-3:  # the closed forms cancel catastrophically: leading Taylor terms
        t2 = t * t
        return t / 2 - t * t2 / 24, 1 - t2 / 6, 1 / 12 - t2 / 40, 0.5 - t2 / 8
    s, c = np.sin(t), np.cos(t)
    a = (1 - c) / t
    b = (t * s - (1 - c)) / t**2
    cyy = (t * s**2 - 2 * s * (1 - c) + t / 2 - np.sin(2 * t) / 4) / t**3
    return a, s / t, cyy - b**2, b


def no_shear_pose(theta, length):
    """Hand displacement (y, z) from the grasp pose that keeps the petiole on its pure-bending arc.

    Parameters
    ----------
    theta : float
        Hand rotation about X (rad).
    length : float
        Free petiole length (m).

    Returns
    -------
    tuple of 2 float
        ``y = -L (1 - cos θ)/θ`` and ``z = -L (1 - sin θ/θ)`` (m).
    """
    a, b_, _, _ = arc_functions(theta)
    return -length * a, -length * (1 - b_)


def reference_run(params, t_end, y_rate, z_rate, theta_rate, on_arc=False, rtol=1e-10, atol=1e-13):
    """Integrate ramp inputs y = y_rate t, z = z_rate t, thetaX = theta_rate t.

    With ``on_arc``, the pure-bending arc's pose (``-L (1 - cos θ)/θ`` lateral, ``-L (1 - sin θ/θ)`` vertical) is
    added to (y, z), and its rate to the damper's.

    Returns (dense solution, forces(t) -> (3,) of Fy, Fz, Mx, event name or None, event time or None,
    fractureBendingShare at the end or at the event).
    """
    p = params
    L, EI = p["petioleLength"], p["petioleBendingStiffness"]
    f_lim = p["gripFriction"] * p["gripNormalForce"]

    def loads(t, x, engaged=True):
        s, dt_, d, yb, zb, vyb, vzb, db = x
        th = theta_rate * t
        a, b_, pc, bc = arc_functions(th)
        yh = y_rate * t - (L * a if on_arc else 0.0)
        zh = z_rate * t - (L * (1 - b_) if on_arc else 0.0)
        eng = 1.0 if engaged else 0.0
        rho_y, rho_z = yh - yb, L + (zh - s) - zb
        delta, e = rho_y + L * a, rho_z - L * b_
        k_lat = EI / (L**3 * pc)
        dz = z_rate + (L * (th * np.cos(th) - np.sin(th)) / th**2 * theta_rate if on_arc and th else 0.0)
        n = eng * (p["petioleAxialStiffness"] * e + p["petioleAxialDamping"] * (dz - vzb))
        f = eng * k_lat * delta + max(n, 0.0) * rho_y / max(rho_z, 0.05 * L)
        m = -eng * (EI / L * th + L * bc * k_lat * delta)
        base = m + rho_z * f - rho_y * n
        return n, f, m, base

    def rhs(t, x, engaged=True):
        s, dt_, d, yb, zb, vyb, vzb, db = x
        n, f, m, base = loads(t, x, engaged)
        load = np.hypot(f, n)
        slip_rate = (load - f_lim) / p["gripSlipViscosity"] * n / load if load > f_lim else 0.0
        tc = abs(f) / p["bladeTearStrength"]
        d_tear = ((tc - 1) / p["bladeTearTime"] if tc > 1 else 0.0) + abs(slip_rate) * load / p["bladeTearEnergy"]
        bend = (base / p["petioleBendingStrength"]) ** 2
        crit = (max(n, 0.0) / p["petioleTensileStrength"]) ** 2 + bend
        d_dmg = (crit - 1) / p["petioleFractureTime"] if crit > 1 else 0.0
        d_bend = d_dmg * bend / crit if crit > 1 else 0.0
        ay = (f - p["branchLateralStiffness"] * yb - p["branchDamping"] * vyb) / p["branchMass"]
        az = (n - p["branchStiffness"] * zb - p["branchDamping"] * vzb) / p["branchMass"]
        return [slip_rate, d_tear, d_dmg, vyb, vzb, ay, az, d_bend]

    def ev(index, level, name):
        def f(t, x):
            return x[index] - level
        f.terminal, f.direction, f.__name__ = True, 1, name
        return f

    events = [ev(2, 1.0, "detached"), ev(1, 1.0, "torn"), ev(0, p["gripLength"], "pulledOut")]
    sol = solve_ivp(rhs, (0, t_end), np.zeros(8), method="LSODA", rtol=rtol, atol=atol, events=events,
                    dense_output=True, max_step=1e-3)
    event, t_event = None, None
    for e, te in zip(events, sol.t_events):
        if len(te) and (t_event is None or te[0] < t_event):
            event, t_event = e.__name__, float(te[0])
    final = sol.y[:, -1]
    share = final[7] / final[2] if final[2] > 0 else 0.0

    def forces(t):
        if t_event is not None and t >= t_event:
            return np.zeros(3)
        x = sol.sol(t)
        n, f, m, _ = loads(t, x)
        return np.array([-f, -n, m])

    return sol.sol, forces, event, t_event, share
