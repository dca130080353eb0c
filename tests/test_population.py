"""The simulated leaf population."""

import numpy as np
import pytest
from scipy.stats import spearmanr

from tea_cosim.errors import InputError
from tea_cosim.plant import LEAF_PARAMETERS
from tea_cosim.population import LeafPopulation, static_stiffness


def test_same_seed_same_leaves_and_independent_of_the_generator_object():
    a = LeafPopulation().draw(20, random_state=3)
    b = LeafPopulation().draw(20, random_state=np.random.default_rng(3))
    assert [x.parameters for x in a] == [x.parameters for x in b]
    c = LeafPopulation().draw(20, random_state=4)
    assert [x.parameters for x in a] != [x.parameters for x in c]


def test_leaves_set_only_plant_parameters_within_bounds(plant):
    for leaf in LeafPopulation().draw(200, random_state=0):
        assert set(leaf.parameters) <= set(LEAF_PARAMETERS)
        plant.reset(**leaf.parameters)  # raises on any out-of-bounds value


def test_stiffness_spans_tens_to_a_thousand():
    k = np.array([leaf.stiffness for leaf in LeafPopulation().draw(2000, random_state=1)])
    assert 20 < np.percentile(k, 1) < 50 and 700 < np.percentile(k, 99) < 1500


def test_maturity_makes_stiff_branches_carry_strong_petioles():
    leaves = LeafPopulation().draw(500, random_state=2)
    k = [leaf.stiffness for leaf in leaves]
    for name in ("petioleTensileStrength", "petioleBendingStrength", "gripFriction", "bladeTearStrength"):
        rho = spearmanr(k, [leaf.parameters[name] for leaf in leaves]).statistic
        assert rho > 0.5, name


def test_a_sideways_pull_tears_before_it_breaks():
    # the tear strength stays below 2 M_u / L for nearly every leaf (the plant's design rule)
    leaves = LeafPopulation().draw(500, random_state=3)
    ok = [p["bladeTearStrength"] < 2 * p["petioleBendingStrength"] / p["petioleLength"]
          for p in (leaf.parameters for leaf in leaves)]
    assert np.mean(ok) > 0.95


def test_draw_in_range():
    leaves = LeafPopulation().draw_in_range(10, 100.0, 200.0, random_state=0)
    assert all(100 <= leaf.stiffness <= 200 for leaf in leaves)


def test_static_stiffness_is_the_series_value():
    assert static_stiffness({"branchStiffness": 300.0, "petioleAxialStiffness": 3e4}) == pytest.approx(
        1 / (1 / 300 + 1 / 3e4))


@pytest.mark.parametrize("kwargs, match", [
    (dict(k_min=-1.0), "Parameter `k_min`: need 0 < k_min < k_max"),
    (dict(k_min=500.0, k_max=100.0), "Parameter `k_min`"),
    (dict(k_scatter=-0.1), "Parameter `k_scatter`: must be >= 0"),
    (dict(grip_normal_force=0.0), "Parameter `grip_normal_force`"),
])
def test_bad_population(kwargs, match):
    with pytest.raises(InputError, match=match):
        LeafPopulation(**kwargs)


def test_bad_draws():
    with pytest.raises(InputError, match="Parameter `n`"):
        LeafPopulation().draw(0)
    with pytest.raises(InputError, match="Parameter `maturity`"):
        LeafPopulation().draw(2, maturity=[0.5, 1.5])
    with pytest.raises(InputError, match="Parameter `random_state`"):
        LeafPopulation().draw(2, random_state="seed")
    with pytest.raises(InputError, match="Parameter `branchStiffness`: must be > 0"):
        static_stiffness({"branchStiffness": -3.0})


def test_the_first_leaves_do_not_depend_on_how_many_are_drawn():
    few = LeafPopulation().draw(3, random_state=5)
    many = LeafPopulation().draw(30, random_state=5)
    assert [x.parameters for x in few] == [x.parameters for x in many[:3]]


def test_draw_in_range_checks_its_count():
    with pytest.raises(InputError, match="Parameter `n`: expected a whole number >= 1, got 0"):
        LeafPopulation().draw_in_range(0, 10.0, 20.0)
