"""Long runs stay flat: 10,000 co-simulated trials in one process, no memory growth, no files left behind."""

import gc
import os
import tempfile

import numpy as np

from tea_cosim.cosim import StopCondition, TrajectoryReference
from tea_cosim.population import LeafPopulation


def _rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_ten_thousand_trials_in_one_process(cosim, tmp_path, monkeypatch):
    # short trials (a 0.3 s pull-and-turn and a short hold) keep this to seconds; each is a full trial: a
    # new leaf, a reset arm with its own sensor seed, robot and FMU stepped and recorded
    t = np.array([0.0, 0.3])
    ref = TrajectoryReference(t, [[0.0, 0.0, 0.0], [-0.004, 0.003, 0.3]])
    stop = StopCondition(hold=0.05)
    leaves = [leaf.parameters for leaf in LeafPopulation().draw(50, random_state=0)]
    # a private temporary folder: other programs on the machine share the usual one
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for i in range(200):  # warm-up: allocator pools and caches reach their working size
        cosim.run(ref, leaf=leaves[i % 50], random_state=i, stop=stop)
    gc.collect()
    before = _rss_mb()
    outcomes = np.zeros(3, int)
    for i in range(10_000):
        rec = cosim.run(ref, leaf=leaves[i % 50], random_state=i, stop=stop)
        outcomes[int(rec.outcome)] += 1
    gc.collect()
    growth = _rss_mb() - before
    assert growth < 50.0, f"memory grew by {growth:.1f} MB over 10,000 trials"
    assert outcomes.sum() == 10_000
    assert os.listdir(tmp_path) == []
