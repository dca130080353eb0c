"""Learned primitives, the motion-time law and the strategies that make motions."""

import warnings

import numpy as np
import pytest

from tea_cosim.errors import InputError
from tea_cosim.motion import (
    STRATEGIES,
    Motion,
    PluckingModel,
    Strategy,
    final_displacement_rmse,
    generate,
    get_strategy,
    register_strategy,
)
from tea_cosim.promp import combine
from tea_cosim.timing import ExtrapolationWarning


def test_group_means_and_motion_times(model, demo_set):
    assert model.k1 == pytest.approx(np.mean([d.stiffness for d in demo_set.low]))
    assert model.k2 == pytest.approx(np.mean([d.stiffness for d in demo_set.high]))
    assert model.T2 > model.T1
    assert model.padded_length == max(d.motion_time for d in demo_set.learning)


def test_motion_time_follows_the_law(model):
    for k in (80.0, 200.0, 450.0):
        m = generate(model, k)
        assert m.motion_time == round(model.timing.predict(k))
        assert np.allclose(np.diff(m.time), 0.1)


def test_activations_interpolate_between_the_groups(model):
    a1, a2 = model.activations(np.sqrt(model.k1 * model.k2))
    assert 0 < a1 < 1 and a1 + a2 == pytest.approx(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        assert model.activations(model.k1 / 2) == (1.0, 0.0)


def test_probabilistic_at_the_group_means_gives_the_primitives(model):
    for k, prim in ((model.k1, model.low), (model.k2, model.high)):
        m = generate(model, k, "probabilistic")
        np.testing.assert_allclose(m.positions, model.render(prim, m.motion_time), atol=1e-9)


def test_probabilistic_is_the_product_of_the_two_primitives(model):
    k = 200.0
    m = generate(model, k, "probabilistic")
    expected = model.render(combine([model.low, model.high], model.activations(k)), m.motion_time)
    np.testing.assert_allclose(m.positions, expected)


def test_non_probabilistic_is_the_weighted_mean(model):
    k = 200.0
    a1, a2 = model.activations(k)
    m = generate(model, k, "non_probabilistic")
    expected = a1 * model.render(model.low, m.motion_time) + a2 * model.render(model.high, m.motion_time)
    np.testing.assert_allclose(m.positions, expected, atol=1e-12)


def test_ablations_drop_their_components(model):
    full = generate(model, 300.0, "probabilistic").positions
    yz = generate(model, 300.0, "y_z").positions
    z = generate(model, 300.0, "z").positions
    assert np.all(yz[:, 2] == 0) and np.allclose(yz[:, :2], full[:, :2])
    assert np.all(z[:, [0, 2]] == 0) and np.allclose(z[:, 1], full[:, 1])


def test_contextual_motion_grows_with_stiffness(model):
    soft, stiff = generate(model, 60.0, "contextual"), generate(model, 700.0, "contextual")
    assert stiff.final_displacement[2] > soft.final_displacement[2]
    assert stiff.motion_time > soft.motion_time


def test_extrapolation_is_recorded_not_warned(model):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = generate(model, 5000.0, "probabilistic")
    assert m.extrapolated
    assert not generate(model, np.sqrt(model.k1 * model.k2)).extrapolated


def test_motions_start_at_the_grasp_and_convert(model):
    m = generate(model, 250.0)
    # the ridge fit of 12 basis functions to a steep start leaves a small offset at step 0
    assert np.all(np.abs(m.positions[0]) < [2e-3, 2e-3, 0.08])
    ref = m.reference()
    assert ref.duration == pytest.approx(m.time[-1])
    demo = m.as_demonstration()
    assert demo.stiffness == 250.0 and demo.metadata["strategy"] == "probabilistic"


def test_a_user_strategy_can_be_added(model):
    class Slow(Strategy):
        name = "slow_probabilistic"

        def positions(self, model, k, T):
            return generate(model, k).positions * 0.5

    register_strategy(Slow())
    try:
        m = generate(model, 300.0, "slow_probabilistic")
        assert isinstance(m, Motion) and m.strategy == "slow_probabilistic"
    finally:
        STRATEGIES.pop("slow_probabilistic")


def test_table_two_rmse_has_intervals(model, demo_set):
    res = final_displacement_rmse(model, demo_set.heldout, "probabilistic", n_bootstrap=200, random_state=0)
    assert res["rmse"].shape == (3,) and np.all(res["ci_low"] <= res["rmse"]) and np.all(res["rmse"] <= res["ci_high"])
    assert res["errors"].shape == (len(demo_set.heldout), 3)
    # the generated motions resemble the taught ones to within a few centimetres and a fraction of a radian
    assert res["rmse"][0] < 0.02 and res["rmse"][1] < 0.03 and res["rmse"][2] < 0.8


@pytest.mark.parametrize("k", [0.0, -10.0, np.nan])
def test_bad_stiffness(model, k):
    with pytest.raises(InputError, match="Parameter `k`: must be finite and > 0"):
        generate(model, k)


def test_unknown_strategy(model):
    with pytest.raises(InputError, match=r"Parameter `strategy`: unknown strategy 'spin'; expected one of \["):
        generate(model, 100.0, "spin")
    with pytest.raises(InputError, match="Parameter `strategy`: expected a Strategy instance"):
        register_strategy("spin")
    assert get_strategy(STRATEGIES["z"]) is STRATEGIES["z"]


def test_too_few_demonstrations(demo_set):
    with pytest.raises(InputError, match="Parameter `low`: need at least 2 demonstrations, got 1"):
        PluckingModel.learn(demo_set.low[:1], demo_set.high)
    with pytest.raises(InputError, match="Parameter `high`: expected Demonstration objects"):
        PluckingModel.learn(demo_set.low, [1, 2, 3])


def test_a_non_model_is_refused():
    with pytest.raises(InputError, match="Parameter `model`: expected a PluckingModel"):
        generate(object(), 100.0)


def test_the_model_pickles_with_plain_pickle(model):
    import pickle

    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(generate(again, 250.0).positions, generate(model, 250.0).positions)
    assert again.timing.formula == model.timing.formula


def test_a_law_that_does_not_converge_drops_out(demo_set, monkeypatch):
    import tea_cosim.timing as timing
    from tea_cosim.errors import SolverError

    real = timing.fit_timing

    def flaky(k, T, family, **kw):
        if family == "binomial_power":
            raise SolverError("fit_timing: family 'binomial_power' did not converge")
        return real(k, T, family, **kw)

    monkeypatch.setattr(timing, "fit_timing", flaky)
    m = PluckingModel.learn(demo_set.low, demo_set.high, n_bootstrap=0, random_state=0)
    assert m.timing.family != "binomial_power"
    assert [f for f, _ in m.timing_failures] == ["binomial_power"]


def test_taught_speed_rendering_keeps_the_padded_axis_and_stretch_squeezes_it(model):
    """R1: a motion shorter than the padded length is its first T steps, not the whole phase squeezed."""
    from tea_cosim.motion import PluckingModel

    T = model.motion_time(model.k1)
    assert T < model.padded_length
    taught = model.render(model.low, T)
    np.testing.assert_allclose(taught, model.low.mean_trajectory(model.padded_length)[:T], atol=1e-12)
    stretch = PluckingModel(model.low, model.high, model.timing, model.k1, model.k2, model.padded_length,
                            rendering="stretch").render(model.low, T)
    np.testing.assert_allclose(stretch, model.low.mean_trajectory(T))
    # the squeezed motion is ahead of the taught one half-way through
    assert abs(stretch[T // 2, 2]) > abs(taught[T // 2, 2])
    # longer than the padded axis: the hand holds its end pose
    long = model.render(model.high, model.padded_length + 5)
    np.testing.assert_allclose(long[-6:], np.repeat(long[-6:-5], 6, axis=0))


def test_a_trajectory_on_whole_steps_renders_as_a_primitive_does(model):
    """render_steps (for products evaluated on n steps) follows the same rendering as render."""
    from tea_cosim.motion import PluckingModel

    stretch = PluckingModel(model.low, model.high, model.timing, model.k1, model.k2, model.padded_length,
                            rendering="stretch")
    for T in (model.motion_time(model.k1), model.padded_length + 5):
        np.testing.assert_allclose(model.render_steps(model.low.mean_trajectory, T), model.render(model.low, T),
                                   atol=1e-12)
        np.testing.assert_allclose(stretch.render_steps(model.high.mean_trajectory, T),
                                   stretch.render(model.high, T), atol=1e-12)


def test_rendering_is_checked():
    from tea_cosim.errors import InputError
    from tea_cosim.motion import PluckingModel

    with pytest.raises(InputError, match="Parameter `rendering`"):
        PluckingModel(None, None, None, 1.0, 2.0, 10, rendering="warp")
