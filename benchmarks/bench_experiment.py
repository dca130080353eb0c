"""Benchmark of the plucking experiment: 1,000 trials serially and on a 2-worker Dask LocalCluster.

**One trial** is one leaf met by one strategy, as in the paper ("20 trials for each of the four types of
motion"): the plucking run through the co-simulation (robot at 100 Hz, plant FMU at the 10 ms communication
step), its motion generated from the learned model, and its share of the leaf's stiffness measurement (one
measurement per leaf, shared by the four strategies of :data:`tea_cosim.experiment.PAPER_STRATEGIES`). So 1,000
trials are 250 leaves x 4 strategies, that is 250 measurements and 1,000 plucking runs.

The model is taught and learned once before timing (not part of a trial). **Start-up**: the cluster is started
once, and each worker opens its FMU and arm in the thread that runs the tasks (the co-simulation is cached per
thread), as the serial process did before its run; that time is ``cluster_start_s``. Then ``--rounds`` rounds
each run the 1,000 trials serially and on the cluster, back to back, alternating which goes first, so that a
change in the machine's load (it may be shared) falls on both runs of a round. Every parallel table is checked
to be identical to the serial one.

Two efficiencies per round: ``serial / (2 parallel)`` without start-up (a cluster that is already running, as
for a sensitivity study's many runs), and ``serial / (2 (parallel + start-up))`` with it (one run of
``tea-cosim experiment --workers 2`` from scratch). CPU seconds are counted too: the workers' total against the
serial process's shows how much of a lost efficiency is the distribution's own work (``cpu_overhead``) and how
much is waiting for a core that another process holds.

Prints a few lines, then as the last line one JSON object: ``trial`` (the definition above), ``n_trials``,
``n_leaves``, ``rounds``, ``serial_s`` and ``parallel_s`` (medians over rounds), ``serial_s_all`` and
``parallel_s_all`` (every round), ``efficiency`` (median without start-up), ``efficiency_min``,
``efficiency_max``, ``efficiency_all``, ``efficiency_with_startup`` (median), ``efficiency_with_startup_all``,
``cluster_start_s``, ``cluster_processes_s`` (its part until the workers answer), ``cpu_overhead`` (median of workers' CPU / serial CPU), ``trials_per_s`` (parallel, median),
``serial_trials_per_s``, ``n_workers``, ``load_before`` and ``load_after`` (the machine's 1-minute load average:
on 2 cores, anything else running takes a worker's core and the efficiency with it).
"""

import argparse
import json
import os
import resource
import statistics
import time

import pandas as pd

from tea_cosim import experiment as ex
from tea_cosim.sweep import teach_and_learn

N_TRIALS = 1000
N_WORKERS = 2


def warm():
    """Open this process's (this thread's) co-simulation, FMU and arm, once, as the first trial of a run would."""
    ex.get_cosimulation()
    return True


def cpu_seconds():
    """CPU time (user + system, s) this process has used."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main(rounds):
    strategies = ex.PAPER_STRATEGIES
    n_leaves = N_TRIALS // len(strategies)
    _, model = teach_and_learn(0, learn_options={"n_bootstrap": 0})
    warm()
    load_before = os.getloadavg()[0]
    print(f"load average before: {load_before:.2f} on {os.cpu_count()} cores")

    start = time.perf_counter()
    with ex.make_client(n_workers=N_WORKERS) as client:
        client.wait_for_workers(N_WORKERS)
        processes_s = time.perf_counter() - start
        workers = list(client.scheduler_info()["workers"])
        # a task, not client.run: run executes in the worker's event loop thread, the trials in its task thread
        client.gather([client.submit(warm, workers=[w], allow_other_workers=False, pure=False) for w in workers])
        cluster_s = time.perf_counter() - start
        print(f"cluster start ({N_WORKERS} workers, FMU and arm opened in each): {cluster_s:.2f} s "
              f"({processes_s:.2f} s to start the scheduler and worker processes, {cluster_s - processes_s:.2f} s "
              "for the workers' imports and opening the FMU and arm)")

        serial_s, parallel_s, overhead = [], [], []
        for r in range(rounds):
            runs = {}
            for kind in (("serial", "parallel") if r % 2 == 0 else ("parallel", "serial")):
                use = client if kind == "parallel" else None
                cpu_workers = client.run(cpu_seconds)
                cpu_self = cpu_seconds()
                t = time.perf_counter()
                table = ex.run_trials(model, n_leaves, strategies=strategies, seed=0, client=use)
                wall = time.perf_counter() - t
                if kind == "parallel":
                    after = client.run(cpu_seconds)
                    cpu = sum(after[w] - cpu_workers[w] for w in after)
                else:
                    cpu = cpu_seconds() - cpu_self
                runs[kind] = (table, wall, cpu)
            pd.testing.assert_frame_equal(runs["serial"][0], runs["parallel"][0], check_exact=True)
            serial_s.append(runs["serial"][1])
            parallel_s.append(runs["parallel"][1])
            overhead.append(runs["parallel"][2] / runs["serial"][2])
            print(f"round {r + 1}: serial {serial_s[-1]:.2f} s, parallel {parallel_s[-1]:.2f} s, efficiency "
                  f"{serial_s[-1] / (N_WORKERS * parallel_s[-1]):.2f}; CPU {runs['serial'][2]:.2f} s serial, "
                  f"{runs['parallel'][2]:.2f} s on the workers; load {os.getloadavg()[0]:.2f}")
    print("serial and parallel tables are identical in every round")

    eff = [s / (N_WORKERS * p) for s, p in zip(serial_s, parallel_s)]
    eff_start = [s / (N_WORKERS * (p + cluster_s)) for s, p in zip(serial_s, parallel_s)]
    med = statistics.median
    load_after = os.getloadavg()[0]
    print(f"parallel efficiency {med(eff):.2f} (range {min(eff):.2f}-{max(eff):.2f} over {rounds} rounds), "
          f"{med(eff_start):.2f} counting the cluster's start-up of {cluster_s:.2f} s; "
          f"{N_TRIALS / med(parallel_s):.1f} trials/s ({1e3 * med(serial_s) / N_TRIALS:.1f} ms per trial serially)")
    print(json.dumps({
        "trial": "one leaf x one strategy, incl. 1/4 of the leaf's stiffness measurement",
        "n_trials": N_TRIALS,
        "n_leaves": n_leaves,
        "rounds": rounds,
        "serial_s": round(med(serial_s), 3),
        "parallel_s": round(med(parallel_s), 3),
        "serial_s_all": [round(v, 3) for v in serial_s],
        "parallel_s_all": [round(v, 3) for v in parallel_s],
        "efficiency": round(med(eff), 3),
        "efficiency_min": round(min(eff), 3),
        "efficiency_max": round(max(eff), 3),
        "efficiency_all": [round(v, 3) for v in eff],
        "efficiency_with_startup": round(med(eff_start), 3),
        "efficiency_with_startup_all": [round(v, 3) for v in eff_start],
        "cluster_start_s": round(cluster_s, 3),
        "cluster_processes_s": round(processes_s, 3),
        "cpu_overhead": round(med(overhead), 3),
        "trials_per_s": round(N_TRIALS / med(parallel_s), 2),
        "serial_trials_per_s": round(N_TRIALS / med(serial_s), 2),
        "n_workers": N_WORKERS,
        "load_before": round(load_before, 2),
        "load_after": round(load_after, 2),
    }))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="serial + parallel pairs to time (default 3)")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds: expected a whole number >= 1, got {args.rounds}")
    main(args.rounds)
