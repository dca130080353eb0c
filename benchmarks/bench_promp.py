"""Benchmark: learning two ProMPs and generating one combined motion, ours against movement_primitives.

The data are 23 synthetic demonstrations generated here (the simulated teacher, ``tea_cosim.teacher``, is not
written yet): 9 low-stiffness motions of about 25 steps and 14 high-stiffness motions of about 70 steps,
3 DoFs (Y, Z pull and a rotation about X), smooth pull-and-rotate shapes with per-demonstration amplitudes and
sensor noise, seeded. Their lengths follow the paper's law (eq. (10)) at the drawn stiffness, plus jitter.
As in the paper they are shifted to start at 0 and padded with their end values to one length.

Timed, median of several repeats, in the same run on the same data:

* ours: ``ProMP.fit`` of both groups, then ``activations_for`` + ``combine`` + ``mean_trajectory`` at the
  motion time given by the law for an intermediate stiffness;
* movement_primitives 0.9: ``ProMP(n_dims=3).imitate`` of both groups (its EM learning), then
  ``mean_trajectory`` of one of them at the same motion time (it has no combination, so this is the closest
  equivalent generate step).

The final displacements of the primitives and of both combinations are printed for information. With these
synthetic motions (little shape variability, low group padded flat), the product of eqs. (12)-(13) ends
below both primitives: the low primitive is certain that its padded tail is flat, the high one that its start
is near 0, and the product satisfies both. This is the method's behaviour on such data, not a timing matter.

Prints readable lines, then one JSON object as the last line: ``ours_s``, ``movement_primitives_s`` and
``ratio`` (ours / theirs).
"""

import json
import statistics
import time

import numpy as np
from movement_primitives.promp import ProMP as MPProMP

from tea_cosim.promp import ProMP, combine, mean_combination, pad_to_length, shift_to_origin
from tea_cosim.timing import PAPER_LAW, activations_for

SEED = 20200601
N_BASIS = 10
REPEATS = 5


def synthetic_demonstrations(rng):
    """Return (stiffness (23,), list of (T_i, 3) trajectories) for 9 low- and 14 high-stiffness motions."""
    k = np.r_[rng.uniform(40.0, 80.0, 9), rng.uniform(600.0, 1000.0, 14)]
    lengths = np.maximum(np.rint(PAPER_LAW.predict(k) + rng.normal(0.0, 1.5, k.size)).astype(int), 5)
    demos = []
    for ki, T in zip(k, lengths):
        z = np.linspace(0.0, 1.0, T)
        size = np.log(ki) / np.log(1000.0)  # stiffer branches need a larger motion
        smooth = 3 * z**2 - 2 * z**3
        y = 0.015 * size * rng.normal(1.0, 0.1) * np.sin(np.pi * z) * z
        zz = 0.03 * size * rng.normal(1.0, 0.1) * smooth
        theta = 1.2 * size * rng.normal(1.0, 0.1) * smooth**1.5
        traj = np.c_[y, zz, theta] + rng.normal(0.0, 1.0, (T, 3)) * [2e-4, 2e-4, 5e-3]
        demos.append(traj + rng.normal(0.0, 0.01, 3))  # offset of the grasp pose, removed below
    return k, demos


def prepare(demos, length):
    return np.stack([pad_to_length(shift_to_origin(d), length) for d in demos])


def ours(low, high, k_low, k_high, k_new):
    T1, T2 = PAPER_LAW.predict(k_low), PAPER_LAW.predict(k_high)
    p_low = ProMP.fit(low, n_basis=N_BASIS)
    p_high = ProMP.fit(high, n_basis=N_BASIS)
    a1, a2 = activations_for(k_new, PAPER_LAW, T1, T2)
    T = PAPER_LAW.predict_steps(k_new)
    return combine([p_low, p_high], [a1, a2], motion_time=T).mean_trajectory(T)


def theirs(low, high, T):
    out = None
    for group in (low, high):
        n, L, _ = group.shape
        times = np.tile(np.linspace(0.0, 1.0, L), (n, 1))  # a fresh array: imitate normalises it in place
        mp = MPProMP(n_dims=3, n_weights_per_dim=N_BASIS)
        mp.imitate(times, group.copy())
        out = mp
    return out.mean_trajectory(np.linspace(0.0, 1.0, T))


def median_time(fn, *args):
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    rng = np.random.default_rng(SEED)
    k, demos = synthetic_demonstrations(rng)
    length = max(len(d) for d in demos)
    low, high = prepare(demos[:9], length), prepare(demos[9:], length)
    k_low, k_high = float(k[:9].mean()), float(k[9:].mean())
    k_new = float(np.sqrt(k_low * k_high))
    T = PAPER_LAW.predict_steps(k_new)
    lengths = [len(d) for d in demos]
    print(f"demonstrations: 9 low-stiffness ({min(lengths[:9])}-{max(lengths[:9])} steps), "
          f"14 high-stiffness ({min(lengths[9:])}-{max(lengths[9:])} steps), padded to {length} steps, 3 DoFs")
    print(f"groups: k1 = {k_low:.1f} N/m, k2 = {k_high:.1f} N/m; combined motion at k = {k_new:.1f} N/m, T = {T} steps")

    motion = ours(low, high, k_low, k_high, k_new)
    ref = theirs(low, high, T)
    p_low, p_high = ProMP.fit(low, n_basis=N_BASIS), ProMP.fit(high, n_basis=N_BASIS)
    a1, a2 = activations_for(k_new, PAPER_LAW, PAPER_LAW.predict(k_low), PAPER_LAW.predict(k_high))
    finals = {
        "low primitive": p_low.mean_trajectory(T)[-1],
        "high primitive": p_high.mean_trajectory(T)[-1],
        f"probabilistic ({a1:.2f}, {a2:.2f})": motion[-1],
        "mean combination": mean_combination([p_low, p_high], [a1, a2]).mean_trajectory(T)[-1],
    }
    for name, f in finals.items():
        print(f"final displacement, {name:>30}: Y {f[0]:+.4f} m, Z {f[1]:+.4f} m, thetaX {f[2]:+.3f} rad")
    # Sanity check that both libraries learn the same thing: the high-stiffness mean rendered at T.
    ours_high = p_high.mean_trajectory(T)
    print(f"high-stiffness mean, ours vs movement_primitives: max |diff| = {np.abs(ours_high - ref).max(axis=0)} "
          "(different basis widths and learning: ridge vs EM)")

    t_ours = median_time(ours, low, high, k_low, k_high, k_new)
    t_theirs = median_time(theirs, low, high, T)
    print(f"ours (fit x2 + activations + combine + mean): {t_ours * 1e3:.2f} ms (median of {REPEATS})")
    print(f"movement_primitives (imitate x2 + mean): {t_theirs * 1e3:.2f} ms (median of {REPEATS})")
    print(json.dumps({"ours_s": t_ours, "movement_primitives_s": t_theirs, "ratio": t_ours / t_theirs}))


if __name__ == "__main__":
    main()
