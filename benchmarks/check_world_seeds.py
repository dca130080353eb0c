"""The calibration targets over teach seeds 0-9: how robust the calibrated world is, as pass counts.

Prints a line per target, then one JSON object as the last line:
``{"world": ..., "seeds": [...], "targets": {id: {"passes": n, "of": m, "gives_way": bool}}, "all_hold": bool,
"pooled_law": {...}, "exponent_ceiling": {...}, "seconds": s}``: ``pooled_law`` is the binomial power fit over the
taught demonstrations of every seed together (the world's own T(k)); ``exponent_ceiling`` the median over seeds of
the share of teachings that would put b in T3-exponent's band if eq. (10) held exactly at each seed's scatter.
``--fast`` uses three seeds and fewer leaves; ``--held-out`` uses seeds 10-19, which the stored calibration did not
fit on (its objective used seeds 0-9 with common random numbers, so those can flatter it).
"""

import argparse
import json
import time

from tea_cosim.calibration import GIVES_WAY, check_world_seeds, law_over_seeds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="calibrated")
    parser.add_argument("--fast", action="store_true")
    parser.add_argument("--held-out", action="store_true", help="seeds 10-19 instead of 0-9")
    args = parser.parse_args()
    first = 10 if args.held_out else 0
    seeds = list(range(first, first + (3 if args.fast else 10)))
    t0 = time.perf_counter()
    summary, _ = check_world_seeds(args.world, seeds=seeds, n_measure=20 if args.fast else 60,
                                   n_mechanisms=10 if args.fast else 30)
    pooled, per_seed = law_over_seeds(args.world, seeds=seeds, n_synthetic=50 if args.fast else 200)
    seconds = time.perf_counter() - t0
    targets = {}
    for row in summary.itertuples():
        targets[row.id] = {"passes": int(row.passes), "of": int(row.seeds), "gives_way": row.id in GIVES_WAY,
                           "median": None if row.median != row.median else float(row.median)}
        print(f"{row.id:<16} {row.passes}/{row.seeds}  median {row.median:.3g}")
    ok = all(v["passes"] == v["of"] for k, v in targets.items() if not v["gives_way"])
    ceiling = {"median_share_in_band": float(per_seed["share_in_band"].median()),
               "median_relative_scatter": float(per_seed["relative_scatter"].median())}
    print(f"pooled over {pooled['n_demonstrations']} demonstrations: {pooled['formula']}; eq. (10)'s MSE "
          f"{pooled['law_mse_ratio']:.3f} x the best; one teaching's b in the band at most "
          f"{100 * ceiling['median_share_in_band']:.0f} % of the time at this scatter")
    print(json.dumps({"world": args.world, "seeds": seeds, "targets": targets, "all_hold": ok,
                      "pooled_law": {k: pooled[k] for k in ("b", "law_mse_ratio", "n_demonstrations")},
                      "exponent_ceiling": ceiling, "seconds": round(seconds, 1)}))


if __name__ == "__main__":
    main()
