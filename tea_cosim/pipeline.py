"""The study's learning pipeline in one call: demonstrations -> primitives and timing.

Two sources of demonstrations: the simulated teachers (:func:`default_demonstrations`), or a folder of a
user's own CSV logs in the documented format (:func:`load_demonstrations`). Either way :func:`learn` makes
the :class:`~tea_cosim.motion.PluckingModel` that the strategies use.
"""

from pathlib import Path

import numpy as np

from .demos import load_folder, split_by_stiffness
from .errors import InputError
from .motion import PluckingModel
from .teacher import DemonstrationSet, teach_default_set

__all__ = ["default_demonstrations", "load_demonstrations", "learn", "write_example_data", "EXAMPLE_DATA"]

#: A small example data set shipped with the package: simulated demonstrations in the CSV format.
EXAMPLE_DATA = Path(__file__).resolve().parent / "data" / "example_demonstrations"


def default_demonstrations(seed=0, cosim=None, world=None, **kwargs):
    """The simulated teachers' demonstrations of a world: its soft, stiff and intermediate (held-out) groups.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        One seed for the teachers, the leaves and the sensors.
    cosim : tea_cosim.cosim.CoSimulation, optional
        The co-simulation to demonstrate through; a new default one if None.
    world : str or tea_cosim.world.World, optional
        Whose teachers and leaves (:func:`tea_cosim.world.get_world`; the calibrated world by default).
    **kwargs
        Instead of a world, the settings of :func:`~tea_cosim.teacher.teach_default_set` (``n_low``,
        ``n_high``, ``n_heldout``, ``teacher``, ``k_ranges``): the first session's interface, kept for scripts
        that pass their own teacher.

    Returns
    -------
    tea_cosim.teacher.DemonstrationSet
    """
    if kwargs:
        if world is not None:
            raise InputError(f"Parameter `world`: give a world or the teacher settings {sorted(kwargs)}, not both")
        return teach_default_set(cosim=cosim, random_state=seed, **kwargs)
    from .world import teach

    return teach(world, seed=seed, cosim=cosim)


def load_demonstrations(directory, threshold=None, heldout_fraction=0.0, random_state=None):
    """Read every ``*.csv`` in ``directory`` and split them by stiffness into low and high groups.

    Parameters
    ----------
    directory : path-like
        A folder of demonstrations in the CSV format of :mod:`tea_cosim.demos`.
    threshold : float, optional
        Stiffness separating the groups (N/m); by default the geometric mean of the smallest and largest k,
        the operator's split of the paper done by rule. Demonstrations with k below go to ``low``.
    heldout_fraction : float
        Fraction of demonstrations (taken at random from both groups) kept out of learning, in [0, 0.5).
    random_state : numpy.random.Generator or int, optional
        Chooses the held-out demonstrations; unused when ``heldout_fraction`` is 0.

    Returns
    -------
    DemonstrationSet
    """
    demos = load_folder(directory)
    k = np.array([d.stiffness for d in demos])
    if threshold is None:
        threshold = float(np.sqrt(k.min() * k.max()))
    if not 0 <= heldout_fraction < 0.5:
        raise InputError(f"Parameter `heldout_fraction`: must be in [0, 0.5), got {heldout_fraction!r}")
    heldout = []
    if heldout_fraction > 0:
        rng = np.random.default_rng(random_state)
        n_out = int(round(heldout_fraction * len(demos)))
        out = set(rng.choice(len(demos), size=n_out, replace=False).tolist())
        heldout = [d for i, d in enumerate(demos) if i in out]
        demos = [d for i, d in enumerate(demos) if i not in out]
    low, high = split_by_stiffness(demos, threshold)
    if len(low) < 2 or len(high) < 2:
        raise InputError(
            f"Parameter `threshold`: {threshold:.4g} N/m leaves {len(low)} low and {len(high)} high "
            "demonstrations; each group needs at least 2"
        )
    return DemonstrationSet(low=low, high=high, heldout=heldout,
                            k_ranges={"threshold": (float(threshold), float(threshold))})


def learn(demonstrations, **kwargs):
    """Learn the :class:`~tea_cosim.motion.PluckingModel` from a :class:`~tea_cosim.teacher.DemonstrationSet`.

    Parameters
    ----------
    demonstrations : tea_cosim.teacher.DemonstrationSet
        Its ``low`` and ``high`` groups are learned from; ``heldout`` is not used.
    **kwargs
        Passed to :meth:`tea_cosim.motion.PluckingModel.learn` (``n_basis``, ``cov_regularizer``,
        ``timing_family``, ``random_state``...).

    Returns
    -------
    tea_cosim.motion.PluckingModel
    """
    if not isinstance(demonstrations, DemonstrationSet):
        raise InputError(
            f"Parameter `demonstrations`: expected a DemonstrationSet, got {type(demonstrations).__name__}"
        )
    return PluckingModel.learn(demonstrations.low, demonstrations.high, **kwargs)


def write_example_data(directory=EXAMPLE_DATA, seed=1, n_low=4, n_high=4):
    """Write a small simulated demonstration set as CSV files (how :data:`EXAMPLE_DATA` was made).

    Parameters
    ----------
    directory : path-like
        Folder to write into (created if missing); existing files of the same names are replaced.
        Default :data:`EXAMPLE_DATA`.
    seed : int or numpy.random.Generator
        Seed of the teachers, leaves and sensors.
    n_low, n_high : int
        Number of low- and high-stiffness demonstrations, written as ``low_<i>_k<k>.csv`` and
        ``high_<i>_k<k>.csv`` (``<k>`` the measured stiffness in N/m, rounded). One held-out demonstration
        is also taught but not written.

    Returns
    -------
    list of pathlib.Path
        The files written, low group first.
    """
    from .demos import write_csv

    demos = teach_default_set(random_state=seed, n_low=n_low, n_high=n_high, n_heldout=0)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for group in ("low", "high"):
        for i, d in enumerate(getattr(demos, group)):
            path = directory / f"{group}_{i + 1:02d}_k{d.stiffness:.0f}.csv"
            write_csv(d, path)
            paths.append(path)
    return paths
