import numpy as np
import pytest

from tea_cosim.plant import Plant
from tea_cosim.population import static_stiffness


@pytest.fixture(scope="session")
def plant():
    """One plant instance shared by the whole session (opening the FMU costs a few ms)."""
    with Plant() as p:
        yield p


@pytest.fixture(scope="session")
def cosim(plant):
    from tea_cosim.cosim import CoSimulation

    return CoSimulation(plant=plant)


def quick_measure(cosim, leaf, rng):
    """A stand-in for the robot's measurement: the true static stiffness with 3 % noise (for speed)."""
    return static_stiffness(leaf, cosim.plant.parameter_defaults) * (1 + 0.03 * rng.standard_normal())


@pytest.fixture(scope="session")
def demo_set(cosim):
    """The calibrated world's demonstration set, taught once per session with the quick measurement."""
    from tea_cosim.world import teach

    return teach("calibrated", seed=0, cosim=cosim, measure=quick_measure)


@pytest.fixture(scope="session")
def model(demo_set):
    from tea_cosim.motion import PluckingModel

    return PluckingModel.learn(demo_set.low, demo_set.high, n_bootstrap=50, random_state=0)
