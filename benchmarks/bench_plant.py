"""Wall time of a 6 s plant-only trial stepped at 10 ms: our Plant class against fmpy.simulate_fmu.

Both drive the committed FMU with the same sampled pull-and-rotate inputs (with input derivatives) at the
same communication step; each is timed as the median of several repeats, after a warm-up. The last line
printed is one JSON object with ``ours_s``, ``fmpy_s``, ``ratio`` (ours / fmpy) and ``real_time_factor``.
"""

import json
import statistics
import time

import numpy as np
from fmpy import simulate_fmu

from tea_cosim.modelica import default_fmu_path
from tea_cosim.plant import Plant

DURATION, DT, REPEATS = 6.0, 0.01, 7


def inputs():
    t = np.arange(0.0, DURATION + DT / 2, DT)
    theta = 1.2 * np.clip(t / 4.0, 0, 1)
    return t, -0.0125 * theta, 0.006 * np.clip(t / 4.0, 0, 1), theta


def ours(plant, t, y, z, theta):
    start = time.perf_counter()
    plant.run(t, y, z, theta)
    return time.perf_counter() - start


def theirs(t, y, z, theta):
    sig = np.zeros(t.size, dtype=[("time", float), ("y", float), ("z", float), ("thetaX", float), ("dz", float)])
    sig["time"], sig["y"], sig["z"], sig["thetaX"] = t, y, z, theta
    sig["dz"] = np.gradient(z, t)
    start = time.perf_counter()
    simulate_fmu(str(default_fmu_path()), stop_time=DURATION, step_size=DT, output_interval=DT, input=sig,
                 output=["Fy", "Fz", "Mx", "detached", "torn", "pulledOut"])
    return time.perf_counter() - start


def main():
    t, y, z, theta = inputs()
    with Plant() as plant:
        ours(plant, t, y, z, theta)
        ours_s = statistics.median(ours(plant, t, y, z, theta) for _ in range(REPEATS))
    theirs(t, y, z, theta)
    fmpy_s = statistics.median(theirs(t, y, z, theta) for _ in range(REPEATS))
    result = {"ours_s": ours_s, "fmpy_s": fmpy_s, "ratio": ours_s / fmpy_s, "real_time_factor": DURATION / ours_s}
    print(f"6 s trial at {DT * 1e3:.0f} ms: ours {ours_s * 1e3:.2f} ms, fmpy.simulate_fmu {fmpy_s * 1e3:.2f} ms")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
