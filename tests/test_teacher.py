"""The simulated teacher: demonstrations recorded through the co-simulation."""

import numpy as np
import pytest
from scipy.stats import spearmanr

from conftest import quick_measure
from tea_cosim.demos import SAMPLE_RATE_HZ, Demonstration
from tea_cosim.errors import InputError
from tea_cosim.teacher import SimulatedTeacher, TeacherModel
from tea_cosim.world import get_world

WORLD = get_world("calibrated")


def _teacher(measure=quick_measure, random_state=0):
    return SimulatedTeacher(model=WORLD.teacher, population=WORLD.population, measure=measure,
                            random_state=random_state)


def test_default_set_has_the_papers_sizes(demo_set):
    assert (len(demo_set.low), len(demo_set.high), len(demo_set.heldout)) == (9, 14, 10)
    assert all(isinstance(d, Demonstration) for d in demo_set.learning + demo_set.heldout)


def test_demonstrations_are_10hz_and_start_at_the_grasp(demo_set):
    for d in demo_set.learning:
        assert np.allclose(np.diff(d.time), 1 / SAMPLE_RATE_HZ)
        assert np.all(np.abs(d.positions[0]) < 1e-3)


def test_stiffer_branches_take_longer_and_turn_farther(demo_set):
    demos = demo_set.learning + demo_set.heldout
    k = [d.stiffness for d in demos]
    assert spearmanr(k, [d.motion_time for d in demos]).statistic > 0.6
    assert spearmanr(k, [d.positions[-1, 2] for d in demos]).statistic > 0.3
    low_T = np.mean([d.motion_time for d in demo_set.low])
    high_T = np.mean([d.motion_time for d in demo_set.high])
    assert high_T > 1.4 * low_T


def test_teachers_turn_with_lateral_coordination(demo_set):
    for d in demo_set.learning:
        end = d.positions[-1]
        # turn, and move sideways against the turn along the no-shear path
        assert end[2] > 0.5 and end[0] < 0


def test_a_demonstration_ends_a_reaction_time_after_the_leaf_comes_off(cosim, demo_set):
    for d in demo_set.low[:3]:
        off = d.metadata["detach_time_s"]
        assert off <= d.duration <= off + TeacherModel().reaction_time + 1e-9


def test_variability_between_people_and_trials(demo_set):
    people = {d.metadata["teacher"] for d in demo_set.learning}
    assert len(people) == 3
    ends = np.array([d.positions[-1] for d in demo_set.high])
    assert np.all(np.std(ends, axis=0) > 0)


def test_same_seed_same_demonstrations(cosim):
    def teach():
        t = _teacher(random_state=7)
        return t.teach(cosim, 2, 50.0, 100.0, random_state=8)[0]
    a, b = teach(), teach()
    assert all(x == y for x, y in zip(a, b))


def test_a_torn_leaf_is_discarded(cosim, plant):
    teacher = _teacher()
    leaf = dict(plant.parameter_defaults, bladeTearStrength=0.002)
    demo, record = teacher.demonstrate(cosim, leaf, teacher.people[0], random_state=1)
    assert demo is None and record.data["torn"][-1]


def test_the_recorded_stiffness_is_the_measured_one(cosim):
    calls = []

    def measure(c, leaf, rng):
        calls.append(leaf["branchStiffness"])
        return 123.0

    t = _teacher(measure=measure)
    demos, _ = t.teach(cosim, 1, 50.0, 100.0, random_state=0)
    assert demos[0].stiffness == 123.0 and len(calls) >= 1


@pytest.mark.parametrize("kwargs, match", [
    (dict(rotation_rate=0.0), "Parameter `rotation_rate`"),
    (dict(n_people=0), "Parameter `n_people`"),
    (dict(reaction_time=-1.0), "Parameter `reaction_time`"),
])
def test_bad_teacher(kwargs, match):
    with pytest.raises(InputError, match=match):
        TeacherModel(**kwargs)


def test_bad_teach_count(cosim):
    with pytest.raises(InputError, match="Parameter `n`"):
        SimulatedTeacher(measure=quick_measure).teach(cosim, 0, 50.0, 100.0)
