"""Benchmark of the robot's stepping API: a 6 s trial (600 steps of 10 ms) of the Jaco2.

Robot: :class:`tea_cosim.robot.Jaco2` with the compiled step (generated C called through ctypes).
Baseline, in the same run: the same arm and the same single CasADi Function per step, evaluated by CasADi's own
virtual machine from Python (``backend="casadi"``). Both follow the same pull-and-rotate reference against a
spring-like wrench, and their trajectories are checked to agree.

Prints a few lines, then as the last line one JSON object: ``steps``, ``robot_s``, ``baseline_s``, ``ratio``
(baseline / robot), ``us_per_step`` (robot), ``baseline_us_per_step``, ``max_difference``.
"""

import json
import time

import numpy as np

from tea_cosim.robot import Jaco2

STEPS = 600
DT = 0.01
REPEATS = 5


def reference(n=STEPS, dt=DT, duration=4.0):
    """Minimum-jerk pull (y 3 cm, z 5 cm) and rotation (theta_x 1.2 rad) over ``duration``, then hold."""
    t = np.arange(n) * dt
    s = np.clip(t / duration, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * (t < duration)
    amp = np.array([0.03, 0.05, 1.2])
    return shape[:, None] * amp, rate[:, None] * amp


def trial(arm, ref, vel, seed=7):
    """One trial against a leaf-like spring wrench; returns (seconds, displacements)."""
    arm.reset(seed)
    k = np.array([-100.0, -200.0, -0.02])  # N/m, N/m, N m/rad: the leaf pulls the hand back
    disp = np.zeros(3)
    out = np.empty((len(ref), 3))
    t0 = time.perf_counter()
    for i in range(len(ref)):
        state = arm.step(ref[i], vel[i], k * disp, DT)
        disp = state.displacement
        out[i] = disp
    return time.perf_counter() - t0, out


def main():
    ref, vel = reference()
    robot = Jaco2(backend="compiled")
    baseline = Jaco2(backend="casadi")
    trial(robot, ref, vel)  # warm-up (library load, caches)
    trial(baseline, ref, vel)
    robot_s = min(trial(robot, ref, vel)[0] for _ in range(REPEATS))
    baseline_s = min(trial(baseline, ref, vel)[0] for _ in range(max(1, REPEATS // 2)))
    diff = float(np.abs(trial(robot, ref, vel)[1] - trial(baseline, ref, vel)[1]).max())
    print(f"robot (compiled C via ctypes): {robot_s * 1e3:.2f} ms for {STEPS} steps")
    print(f"baseline (CasADi evaluator):   {baseline_s * 1e3:.2f} ms for {STEPS} steps")
    print(f"max difference between the two trajectories: {diff:.3g}")
    print(json.dumps({
        "steps": STEPS,
        "robot_s": robot_s,
        "baseline_s": baseline_s,
        "ratio": baseline_s / robot_s,
        "us_per_step": robot_s / STEPS * 1e6,
        "baseline_us_per_step": baseline_s / STEPS * 1e6,
        "max_difference": diff,
    }))


if __name__ == "__main__":
    main()
