"""Wall time of a 6 s plant-only trial stepped at 10 ms: our Plant class against fmpy.simulate_fmu.

Both drive the committed FMU with the same sampled pull-and-rotate inputs (with input derivatives) at the
same communication step. The two are timed in alternation, after a warm-up, so that both see the same load
on a shared machine; each time is the median of the repeats, and the fastest repeat is reported too. On a
busy machine the absolute times (and the real-time factor) move with the load; the ratio ours / fmpy moves
much less, so compare ratios between runs. The last line printed is one JSON object with ``ours_s``,
``fmpy_s``, ``ratio`` (ours / fmpy, medians), ``real_time_factor`` (6 s over ``ours_s``), ``ours_min_s`` and
``real_time_factor_best`` (over the fastest repeat).
"""

import json
import statistics
import time

import numpy as np
from fmpy import simulate_fmu

from tea_cosim.modelica import default_fmu_path
from tea_cosim.plant import Plant

DURATION, DT, REPEATS = 6.0, 0.01, 15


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
        theirs(t, y, z, theta)
        ours_runs, fmpy_runs = [], []
        for _ in range(REPEATS):
            ours_runs.append(ours(plant, t, y, z, theta))
            fmpy_runs.append(theirs(t, y, z, theta))
    ours_s, fmpy_s = statistics.median(ours_runs), statistics.median(fmpy_runs)
    result = {"ours_s": ours_s, "fmpy_s": fmpy_s, "ratio": ours_s / fmpy_s, "real_time_factor": DURATION / ours_s,
              "ours_min_s": min(ours_runs), "real_time_factor_best": DURATION / min(ours_runs)}
    print(f"6 s trial at {DT * 1e3:.0f} ms: ours {ours_s * 1e3:.2f} ms (fastest {min(ours_runs) * 1e3:.2f} ms), "
          f"fmpy.simulate_fmu {fmpy_s * 1e3:.2f} ms")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
