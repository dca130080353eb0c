"""Benchmark: learning the two ProMPs and rendering their motions, ours against movement_primitives.

The data are 23 synthetic demonstrations made here, so that the benchmark needs no co-simulation: 9
low-stiffness motions of about 25 steps and 14 high-stiffness motions of about 70 steps, 3 DoFs (Y, Z and the
rotation about X), smooth pull-and-rotate shapes with per-demonstration amplitudes and sensor noise, seeded.
Their lengths follow the paper's law (eq. (10)) at the drawn stiffness, plus jitter. As in the paper they are
shifted to start at 0 and padded with their end values to one length.

Like with like, timed in the same run on the same data (median of several repeats):

* **ours**: ``ProMP.fit`` of both groups (ridge weights per demonstration, eq. (6), then their mean and
  covariance, eq. (7)), then both primitives' mean trajectories at the motion time ``T`` the law gives an
  intermediate stiffness;
* **movement_primitives, ridge** (the baseline of ``ratio``): the same estimator with that library's public
  pieces: ``ProMP.weights`` for every demonstration (its ridge regression), the weights' mean and covariance,
  ``from_weight_distribution``, then ``mean_trajectory`` of both at the same ``T``. Both use the same basis:
  ``n_basis`` normalised Gaussians with centres uniform over [0, 1] and movement_primitives' width
  ``h = -1 / (8 M^2 ln 0.7)``, passed to ours as ``width``, and the same ridge factor. The outputs are checked
  to agree (printed ``max |diff|``), so the two timings are of the same computation.

Reported separately, as a different estimator:

* **movement_primitives, EM**: ``ProMP.imitate`` of both groups (its expectation-maximisation learning with a
  noise model, after Lazaric and Ghavamzadeh 2010) and both mean trajectories; its means differ from the ridge
  ones, and so does its cost; ``ratio_em`` is against it;
* **ours, with the combination**: the fits plus ``activations_for``, ``combine`` and the combined mean
  (movement_primitives has no combination), for the cost of the whole generate step.

Prints readable lines, then one JSON object as the last line: ``ours_s``, ``movement_primitives_s`` (ridge),
``ratio`` (ours / movement_primitives ridge), ``movement_primitives_em_s``, ``ratio_em`` (ours / EM),
``ours_with_combination_s``, the agreement ``max_abs_diff_ridge`` and ``max_abs_diff_em`` of the rendered means,
and the settings.
"""

import json
import statistics
import time

import numpy as np
from movement_primitives.promp import ProMP as MPProMP

from tea_cosim.promp import ProMP, combine, pad_to_length, shift_to_origin
from tea_cosim.timing import PAPER_LAW, activations_for

SEED = 20200601
N_BASIS = 10
RIDGE = 1e-6
#: movement_primitives' basis width (its ``_rbfs_1d_sequence`` with ``overlap=0.7``), given to ours as well
WIDTH = -1.0 / (8.0 * N_BASIS**2 * np.log(0.7))
REPEATS = 15
REPEATS_EM = 3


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
    """Shift to the origin and pad to ``length``: (n, length, 3)."""
    return np.stack([pad_to_length(shift_to_origin(d), length) for d in demos])


def ours(low, high, T):
    """Both groups learned, both means rendered at T: (2, T, 3)."""
    prims = [ProMP.fit(g, n_basis=N_BASIS, width=WIDTH, ridge=RIDGE) for g in (low, high)]
    return np.stack([p.mean_trajectory(T) for p in prims])


def ours_with_combination(low, high, k_low, k_high, k_new):
    """Both groups learned and combined for ``k_new`` (eqs. (11)-(14)): the combined mean, (T, 3)."""
    prims = [ProMP.fit(g, n_basis=N_BASIS, width=WIDTH, ridge=RIDGE) for g in (low, high)]
    a = activations_for(k_new, PAPER_LAW, PAPER_LAW.predict(k_low), PAPER_LAW.predict(k_high))
    T = PAPER_LAW.predict_steps(k_new)
    return combine(prims, a, motion_time=T).mean_trajectory(T)


def mp_ridge(low, high, T):
    """The same with movement_primitives' ridge ``weights``: (2, T, 3)."""
    out = []
    for group in (low, high):
        mp = MPProMP(n_dims=3, n_weights_per_dim=N_BASIS)
        L = group.shape[1]
        # a fresh time array for every call: the library normalises it in place
        W = np.stack([mp.weights(np.linspace(0.0, 1.0, L), y, lmbda=RIDGE) for y in group])
        mp.from_weight_distribution(W.mean(axis=0), np.cov(W, rowvar=False))
        out.append(mp.mean_trajectory(np.linspace(0.0, 1.0, T)))
    return np.stack(out)


def mp_em(low, high, T):
    """movement_primitives' EM ``imitate`` of both groups, both means at T: (2, T, 3). A different estimator."""
    out = []
    for group in (low, high):
        n, L, _ = group.shape
        mp = MPProMP(n_dims=3, n_weights_per_dim=N_BASIS)
        mp.imitate(np.tile(np.linspace(0.0, 1.0, L), (n, 1)), group.copy())
        out.append(mp.mean_trajectory(np.linspace(0.0, 1.0, T)))
    return np.stack(out)


def median_time(fn, args, repeats):
    times = []
    for _ in range(repeats):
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
    print(f"basis: {N_BASIS} per DoF, width h = {WIDTH:.5f} (movement_primitives' default) for both; ridge {RIDGE:g}; "
          f"rendered at T = {T} steps (k = {k_new:.1f} N/m between k1 = {k_low:.1f} and k2 = {k_high:.1f} N/m)")

    ref = ours(low, high, T)
    diff_ridge = float(np.abs(ref - mp_ridge(low, high, T)).max())
    diff_em = float(np.abs(ref - mp_em(low, high, T)).max())
    print(f"same outputs: max |ours - movement_primitives ridge| over both means = {diff_ridge:.2e}")
    print(f"different estimator: max |ours - movement_primitives EM| = {diff_em:.2e} (not expected to be 0)")
    if not diff_ridge < 1e-6:
        raise SystemExit(f"the ridge paths disagree ({diff_ridge:.3g}): the timings would not compare like with like")

    t_ours = median_time(ours, (low, high, T), REPEATS)
    t_ridge = median_time(mp_ridge, (low, high, T), REPEATS)
    t_em = median_time(mp_em, (low, high, T), REPEATS_EM)
    t_comb = median_time(ours_with_combination, (low, high, k_low, k_high, k_new), REPEATS)
    print(f"ours, fit x2 + means:                         {t_ours * 1e3:8.2f} ms (median of {REPEATS})")
    print(f"movement_primitives ridge, weights + means:   {t_ridge * 1e3:8.2f} ms (median of {REPEATS}); "
          f"ours / theirs = {t_ours / t_ridge:.3g}")
    print(f"different estimator, movement_primitives EM imitate x2 + means: {t_em * 1e3:8.2f} ms "
          f"(median of {REPEATS_EM}); ours / EM = {t_ours / t_em:.3g}")
    print(f"ours with the combination (fit x2 + activations + combine + mean): {t_comb * 1e3:.2f} ms")
    print(json.dumps({
        "ours_s": t_ours, "movement_primitives_s": t_ridge, "ratio": t_ours / t_ridge,
        "movement_primitives_em_s": t_em, "ratio_em": t_ours / t_em,
        "em_note": "movement_primitives' EM imitate is a different estimator from the ridge fit",
        "ours_with_combination_s": t_comb,
        "max_abs_diff_ridge": diff_ridge, "max_abs_diff_em": diff_em,
        "n_basis": N_BASIS, "width": WIDTH, "ridge": RIDGE, "motion_time": T,
        "repeats": REPEATS, "repeats_em": REPEATS_EM,
    }))


if __name__ == "__main__":
    main()
