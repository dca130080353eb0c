"""Benchmark of the plucking experiment: 1,000 trials serially and on a 2-worker Dask LocalCluster.

**One trial** is one leaf met by one strategy, as in the paper ("20 trials for each of the four types of
motion"): the plucking run through the co-simulation (robot at 100 Hz, plant FMU at the 10 ms communication
step), its motion generated from the learned model, and its share of the leaf's stiffness measurement (one
measurement per leaf, shared by the four strategies of :data:`tea_cosim.experiment.PAPER_STRATEGIES`). So 1,000
trials are 250 leaves x 4 strategies, that is 250 measurements and 1,000 plucking runs.

The model is taught and learned once before timing (not part of a trial). Both timed runs start warm: the serial
process and each worker have already opened their FMU and arm (about 0.2 s, once per process, by design); the
cluster's start-up is reported apart. The two tables are checked to be identical.

Prints a few lines, then as the last line one JSON object: ``trial`` (the definition above), ``n_trials``,
``n_leaves``, ``serial_s``, ``parallel_s``, ``efficiency`` (``serial_s / (2 * parallel_s)``), ``trials_per_s``
(parallel), ``serial_trials_per_s``, ``cluster_start_s``, ``n_workers``, ``load_before`` and ``load_after`` (the
machine's 1-minute load average: on 2 cores, anything else running takes a worker's core and the efficiency with it).
"""

import json
import os
import time

import pandas as pd

from tea_cosim import experiment as ex
from tea_cosim.sweep import teach_and_learn

N_TRIALS = 1000
N_WORKERS = 2


def warm():
    """Open this process's co-simulation (FMU and arm) once, as the first trial of a run would."""
    ex.get_cosimulation()
    return True


def main():
    strategies = ex.PAPER_STRATEGIES
    n_leaves = N_TRIALS // len(strategies)
    _, model = teach_and_learn(0, learn_options={"n_bootstrap": 0})
    warm()
    load_before = os.getloadavg()[0]
    print(f"load average before: {load_before:.2f} on {os.cpu_count()} cores")
    start = time.perf_counter()
    serial = ex.run_trials(model, n_leaves, strategies=strategies, seed=0)
    serial_s = time.perf_counter() - start
    print(f"serial:   {N_TRIALS} trials ({n_leaves} leaves x {len(strategies)} strategies) in {serial_s:.2f} s")

    start = time.perf_counter()
    with ex.make_client(n_workers=N_WORKERS) as client:
        client.wait_for_workers(N_WORKERS)
        client.run(warm)
        cluster_s = time.perf_counter() - start
        start = time.perf_counter()
        parallel = ex.run_trials(model, n_leaves, strategies=strategies, seed=0, client=client)
        parallel_s = time.perf_counter() - start
    print(f"cluster start ({N_WORKERS} workers, FMU opened in each): {cluster_s:.2f} s")
    print(f"parallel: {N_TRIALS} trials on {N_WORKERS} workers in {parallel_s:.2f} s")
    pd.testing.assert_frame_equal(serial, parallel, check_exact=True)
    print("serial and parallel tables are identical")
    efficiency = serial_s / (N_WORKERS * parallel_s)
    load_after = os.getloadavg()[0]
    print(f"parallel efficiency {efficiency:.2f}; {N_TRIALS / parallel_s:.1f} trials/s "
          f"({1e3 * serial_s / N_TRIALS:.1f} ms per trial serially)")
    print(json.dumps({
        "trial": "one leaf x one strategy, incl. 1/4 of the leaf's stiffness measurement",
        "n_trials": N_TRIALS,
        "n_leaves": n_leaves,
        "serial_s": round(serial_s, 3),
        "parallel_s": round(parallel_s, 3),
        "efficiency": round(efficiency, 3),
        "trials_per_s": round(N_TRIALS / parallel_s, 2),
        "serial_trials_per_s": round(N_TRIALS / serial_s, 2),
        "cluster_start_s": round(cluster_s, 3),
        "n_workers": N_WORKERS,
        "load_before": round(load_before, 2),
        "load_after": round(load_after, 2),
    }))


if __name__ == "__main__":
    main()
