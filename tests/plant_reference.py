"""An independent integration of the plant's equations with scipy, for checking the FMU.

The equations are written out again by hand from the Modelica sources (fmus/TeaPlucking), so a slip in the
flattening, the explicit solve, the generated C or the RK4 layer shows up as a disagreement.
"""

import numpy as np
from scipy.integrate import solve_ivp


def reference_run(params, t_end, y_rate, z_rate, theta_rate, rtol=1e-10, atol=1e-13):
    """Integrate ramp inputs y = y_rate t, z = z_rate t, thetaX = theta_rate t.

    Returns (times, forces (n, 3) of Fy, Fz, Mx, event name or None, event time or None).
    """
    p = params
    kS = 12 * p["petioleBendingStiffness"] / p["petioleLength"] ** 3
    kC = 6 * p["petioleBendingStiffness"] / p["petioleLength"] ** 2
    kR = 4 * p["petioleBendingStiffness"] / p["petioleLength"]
    f_lim = p["gripFriction"] * p["gripNormalForce"]

    def loads(t, x, engaged=True):
        s, dt_, d, yb, zb, vyb, vzb = x
        yh, zh, th = y_rate * t, z_rate * t, theta_rate * t
        eng = 1.0 if engaged else 0.0
        delta, psi, e = yh - yb, -th, (zh - s) - zb
        n = eng * (p["petioleAxialStiffness"] * e + p["petioleAxialDamping"] * (z_rate - vzb))
        f = eng * (kS * delta - kC * psi)
        m = eng * (kR * psi - kC * delta)
        return n, f, m

    def rhs(t, x, engaged=True):
        s, dt_, d, yb, zb, vyb, vzb = x
        n, f, m = loads(t, x, engaged)
        load = np.hypot(f, n)
        slip_rate = (load - f_lim) / p["gripSlipViscosity"] * n / load if load > f_lim else 0.0
        tc = abs(f) / p["bladeTearStrength"]
        d_tear = ((tc - 1) / p["bladeTearTime"] if tc > 1 else 0.0) + abs(slip_rate) * load / p["bladeTearEnergy"]
        base = m + f * p["petioleLength"]
        crit = (max(n, 0.0) / p["petioleTensileStrength"]) ** 2 + (base / p["petioleBendingStrength"]) ** 2
        d_dmg = (crit - 1) / p["petioleFractureTime"] if crit > 1 else 0.0
        ay = (f - p["branchLateralStiffness"] * yb - p["branchDamping"] * vyb) / p["branchMass"]
        az = (n - p["branchStiffness"] * zb - p["branchDamping"] * vzb) / p["branchMass"]
        return [slip_rate, d_tear, d_dmg, vyb, vzb, ay, az]

    def ev(index, level, name):
        def f(t, x):
            return x[index] - level
        f.terminal, f.direction, f.__name__ = True, 1, name
        return f

    events = [ev(2, 1.0, "detached"), ev(1, 1.0, "torn"), ev(0, p["gripLength"], "pulledOut")]
    sol = solve_ivp(rhs, (0, t_end), np.zeros(7), method="LSODA", rtol=rtol, atol=atol, events=events,
                    dense_output=True, max_step=1e-3)
    event, t_event = None, None
    for e, te in zip(events, sol.t_events):
        if len(te) and (t_event is None or te[0] < t_event):
            event, t_event = e.__name__, float(te[0])

    def forces(t):
        if t_event is not None and t >= t_event:
            return np.zeros(3)
        x = sol.sol(t)
        n, f, m = loads(t, x)
        return np.array([-f, -n, m])

    return sol.sol, forces, event, t_event
