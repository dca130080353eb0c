"""Wall time of a 6 s closed-loop trial (Jaco2 + leaf FMU) at a 10 ms communication step, and where it goes.

The trial: a smooth pull-and-rotate reference (to theta_x = 0.8 rad with the shear-free y = -0.0125 theta_x and a
5 mm lift, over 5 s, then held 1 s) on the default leaf, with ``StopCondition(on_flags=())`` so that no event can end
it early: 600 robot periods of 10 ms, each one arm step and one plant step. Timed as the median of several
repeats after a warm-up.

Shares come from a separate, instrumented run of the same trial: the arm's ``step``/``reset`` and the plant's
``step``/``reset``/``read_outputs``/``read_flags_array`` are wrapped with ``time.perf_counter`` accumulators on the
instances. ``robot_share`` is the time inside the arm's methods (compiled C step and its Python wrapper),
``fmu_share`` inside the plant's (ctypes calls into the FMU and their Python), ``master_share`` the rest of
``CoSimulation.run`` (reference sampling, interpolation, the record table, stop checks). The wrappers' own cost
(two clock reads per call) is in the instrumented total and mostly lands in the master's share; the instrumented
total is printed beside the plain one so the distortion is visible.

Prints a few lines, then as the last line one JSON object with ``trial_s``, ``robot_share``, ``fmu_share``,
``master_share``, ``real_time_factor`` (simulated seconds per wall-clock second), ``instrumented_s``,
``simulated_s``, ``periods`` and ``target_real_time_factor`` (300).
"""

import json
import statistics
import time

import numpy as np

from tea_cosim.cosim import CoSimulation, StopCondition, TrajectoryReference

MOTION_S, HOLD_S, STEP, REPEATS = 5.0, 1.0, 0.01, 9
TARGET_RTF = 300.0


def reference():
    """Minimum-jerk pull-and-rotate over MOTION_S, sampled at 100 Hz."""
    t = np.linspace(0.0, MOTION_S, int(round(MOTION_S / STEP)) + 1)
    s = t / MOTION_S
    shape = s**3 * (10 - 15 * s + 6 * s**2)
    theta = 0.8 * shape
    return TrajectoryReference(t, np.column_stack([-0.0125 * theta, 0.005 * shape, theta]))


def run(cosim, ref, stop):
    start = time.perf_counter()
    record = cosim.run(ref, random_state=7, stop=stop)
    return time.perf_counter() - start, record


def instrumented(cosim, ref, stop):
    """One run with the arm's and the plant's methods timed; returns (total s, {robot, fmu} s, record)."""
    spent = {"robot": 0.0, "fmu": 0.0}
    clock = time.perf_counter

    def timed(fn, bucket):
        def wrapper(*args, **kwargs):
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[bucket] += clock() - t0
        return wrapper

    patched = [(cosim.arm, name, "robot") for name in ("step", "reset")]
    patched += [(cosim.plant, name, "fmu") for name in ("step", "reset", "read_outputs", "read_flags_array")]
    for obj, name, bucket in patched:
        setattr(obj, name, timed(getattr(obj, name), bucket))  # instance attribute shadows the method
    try:
        total, record = run(cosim, ref, stop)
    finally:
        for obj, name, _ in patched:
            delattr(obj, name)
    return total, spent, record


def main():
    cosim = CoSimulation(step=STEP)
    ref, stop = reference(), StopCondition(on_flags=(), hold=HOLD_S)
    _, record = run(cosim, ref, stop)  # warm-up: FMU instance, compiled arm step, caches
    simulated = float(record.data["time"][-1])
    periods = len(record) - 1
    assert abs(simulated - (MOTION_S + HOLD_S)) < 1e-9 and record.stop_reason == "end of motion", record.stop_reason
    times = [run(cosim, ref, stop)[0] for _ in range(REPEATS)]
    trial_s = statistics.median(times)

    rows = []
    for _ in range(REPEATS):
        total, spent, rec = instrumented(cosim, ref, stop)
        rows.append((total, spent["robot"] / total, spent["fmu"] / total))
    np.testing.assert_array_equal(rec.data["Fz"], record.data["Fz"])  # the wrappers change nothing
    instrumented_s = statistics.median(r[0] for r in rows)
    robot_share = statistics.median(r[1] for r in rows)
    fmu_share = statistics.median(r[2] for r in rows)
    master_share = 1.0 - robot_share - fmu_share
    rtf = simulated / trial_s

    flags = [f for f in record.flags if record.data[f].any()]
    print(f"trial: {simulated:g} s simulated, {periods} periods of {STEP * 1e3:g} ms, {record.stop_reason}, "
          f"plant flags raised: {flags or 'none'}")
    print(f"wall time: median {trial_s * 1e3:.2f} ms of {REPEATS} (min {min(times) * 1e3:.2f}, "
          f"max {max(times) * 1e3:.2f}); {trial_s / periods * 1e6:.1f} us per period")
    print(f"real-time factor: {rtf:.0f} (target >= {TARGET_RTF:g}: {'met' if rtf >= TARGET_RTF else 'NOT met'})")
    print(f"instrumented run: {instrumented_s * 1e3:.2f} ms; robot {robot_share:.1%}, FMU {fmu_share:.1%}, "
          f"master {master_share:.1%}")
    print(json.dumps({
        "trial_s": trial_s,
        "robot_share": robot_share,
        "fmu_share": fmu_share,
        "master_share": master_share,
        "real_time_factor": rtf,
        "instrumented_s": instrumented_s,
        "simulated_s": simulated,
        "periods": periods,
        "target_real_time_factor": TARGET_RTF,
    }))


if __name__ == "__main__":
    main()
