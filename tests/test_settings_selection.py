"""The unreported method settings: the three products, the settings' strategies, and the cross-validation."""

import warnings

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from tea_cosim.demos import Demonstration
from tea_cosim.errors import InputError, SolverError
from tea_cosim.motion import Probabilistic, PluckingModel, _prepare
from tea_cosim.promp import (PRODUCTS, ProMP, combine, combined_trajectory, step_product, trajectory_product)
from tea_cosim.settings_selection import (DEFAULT_SETTINGS, MethodSettings, _residual_variance, cross_validate,
                                          one_at_a_time, select_settings, settings_grid, strategies_for)
from tea_cosim.teacher import DemonstrationSet
from tea_cosim.timing import FAMILIES, ExtrapolationWarning, activations_for, fit_timing


def _pair(seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 15)

    def demos(scale):
        return np.stack([np.c_[a * t, a * t ** 2, np.sin(a * t)] for a in rng.normal(scale, 0.1, 6)])

    return ProMP.fit(demos(1.0), n_basis=5), ProMP.fit(demos(2.0), n_basis=5)


# ------------------------------------------------------------------------------------------------- products
def test_trajectory_product_is_the_product_of_the_noisy_trajectory_gaussians():
    low, high = _pair()
    a, T, noise = np.array([0.3, 0.7]), 12, 1e-3
    mean, cov = trajectory_product([low, high], a, T, noise_var=noise)
    # direct: precision-weighted, with the relative noise of the docstring
    var = np.stack([np.diagonal(p.step_covariances(T), axis1=1, axis2=2) for p in (low, high)]).mean(axis=(0, 1))
    R = np.diag(np.repeat(noise * var, T))
    P, h = 0.0, 0.0
    for p, al in zip((low, high), a):
        mu, C = p.trajectory_distribution(T)
        Pi = np.linalg.inv(C + R)
        P, h = P + al * Pi, h + al * Pi @ mu.T.reshape(-1)
    S = np.linalg.inv(P)
    np.testing.assert_allclose(mean, (S @ h).reshape(3, T).T, atol=1e-10)
    np.testing.assert_allclose(cov, S, atol=1e-10 * np.abs(S).max())


def test_trajectory_product_tends_to_the_weight_product_as_the_noise_vanishes():
    low, high = _pair(1)
    weight = combine([low, high], [0.4, 0.6], 20).mean_trajectory()
    coarse = np.abs(trajectory_product([low, high], [0.4, 0.6], 20, noise_var=1e-2)[0] - weight).max()
    fine = np.abs(trajectory_product([low, high], [0.4, 0.6], 20, noise_var=1e-7)[0] - weight).max()
    assert fine < 1e-4 < coarse


def test_step_product_is_the_product_at_each_step():
    low, high = _pair(2)
    a, T = np.array([0.6, 0.4]), 9
    mean, cov = step_product([low, high], a, T)
    for t in range(T):
        P, h = 0.0, 0.0
        for p, al in zip((low, high), a):
            Pi = np.linalg.inv(p.step_covariances(T)[t])
            P, h = P + al * Pi, h + al * Pi @ p.mean_trajectory(T)[t]
        np.testing.assert_allclose(mean[t], np.linalg.solve(P, h), atol=1e-10)
        np.testing.assert_allclose(cov[t], np.linalg.inv(P), atol=1e-10)


@pytest.mark.parametrize("product", PRODUCTS)
def test_every_product_gives_back_a_primitive_activated_alone(product):
    low, high = _pair(3)
    mean, step_cov = combined_trajectory([low, high], [0.0, 1.0], 10, product, noise_var=1e-3)
    np.testing.assert_allclose(mean, high.mean_trajectory(10), atol=1e-9)
    assert step_cov.shape == (10, 3, 3)


def test_an_unknown_product_is_refused():
    low, high = _pair()
    with pytest.raises(InputError, match="Parameter `product`"):
        combined_trajectory([low, high], [0.5, 0.5], 10, "outer")
    with pytest.raises(InputError, match="Parameter `noise_var`"):
        trajectory_product([low, high], [0.5, 0.5], 10, noise_var=0.0)


# ------------------------------------------------------------------------------------------------- settings
@pytest.mark.parametrize("field, value, match", [
    ("n_basis", 1, "n_basis"), ("width_scale", 0.0, "width_scale"), ("ridge", -1.0, "ridge"),
    ("cov_regularizer", float("nan"), "cov_regularizer"), ("covariance", "banded", "covariance"),
    ("product", "outer", "product"),
])
def test_settings_are_checked(field, value, match):
    with pytest.raises(InputError, match=f"Parameter `{match}`"):
        MethodSettings(**{field: value})


def _synthetic_set(seed=0, n=5):
    """Demonstrations of a smooth family whose size and length grow with k (no co-simulation)."""
    rng = np.random.default_rng(seed)

    def demo(k):
        T = int(20 + 10 * np.log(k / 30))
        s = np.linspace(0, 1, T)
        amp = np.log(k) * rng.normal(1.0, 0.05)
        pos = np.c_[-0.01 * amp * s, 0.01 * amp * s ** 2, 0.3 * amp * s] + rng.normal(0, 1e-4, (T, 3))
        return Demonstration.from_positions(pos, stiffness=float(k))

    low = [demo(k) for k in np.geomspace(30, 100, n)]
    high = [demo(k) for k in np.geomspace(350, 1000, n)]
    return DemonstrationSet(low=low, high=high, heldout=[])


def test_the_weight_product_strategy_is_the_studys_probabilistic_one():
    ds = _synthetic_set()
    model = PluckingModel.learn(ds.low, ds.high, n_bootstrap=0, contextual=False)
    prob, mean, yz, z = strategies_for(DEFAULT_SETTINGS)
    assert [s.name for s in (prob, mean, yz, z)] == ["probabilistic", "non_probabilistic", "y_z", "z"]
    np.testing.assert_array_equal(prob(model, 150.0).positions, Probabilistic()(model, 150.0).positions)
    assert np.all(yz(model, 150.0).positions[:, 2] == 0) and np.all(z(model, 150.0).positions[:, [0, 2]] == 0)
    traj = strategies_for(MethodSettings(product="trajectory"))[0](model, 150.0).positions
    assert traj.shape == prob(model, 150.0).positions.shape and not np.allclose(traj, prob(model, 150.0).positions)


@pytest.mark.parametrize("product", PRODUCTS)
def test_cross_validation_is_the_leave_one_out_log_likelihood(product):
    ds = _synthetic_set(1, n=3)
    s = MethodSettings(n_basis=6, cov_regularizer=1e-2, product=product, noise_var=1e-3)
    table = cross_validate([ds], [s])
    # by hand, with scipy's density and the public algebra
    everyone = ds.low + ds.high
    L = max(d.motion_time for d in everyone)
    total = 0.0
    for i, d in enumerate(everyone):
        rest = [e for j, e in enumerate(everyone) if j != i]
        low = [e for e in ds.low if e is not d]
        high = [e for e in ds.high if e is not d]
        k = np.array([e.stiffness for e in rest])
        T = np.array([e.motion_time for e in rest], dtype=float)
        fits = []
        for family in FAMILIES:  # least MSE of those that converge, as the study selects
            try:
                fits.append(fit_timing(k, T, family, n_bootstrap=0))
            except SolverError:
                pass
        law = min(fits, key=lambda m: m.mse)
        T1, T2 = law.predict(np.mean([e.stiffness for e in low])), law.predict(np.mean([e.stiffness for e in high]))

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtrapolationWarning)  # the left-out end of the range
            a = np.array(activations_for(d.stiffness, law, T1, T2))
        prims, noise = [], []
        for g in (low, high):
            Y = _prepare(g, L)
            prims.append(ProMP.fit(Y, n_basis=6, width=s.width, ridge=s.ridge, cov_regularizer=s.cov_regularizer))
            noise.append(_residual_variance(Y, 6, s.width, s.ridge))
        obs = a[0] * noise[0] + a[1] * noise[1]
        x = _prepare([d], L)[0]
        if product == "per_step":
            mean, step_cov = step_product(prims, a)
            total += sum(multivariate_normal(mean[t], step_cov[t] + np.diag(obs)).logpdf(x[t]) for t in range(L))
            continue
        if product == "weight":
            mean, cov = combine(prims, a).trajectory_distribution()
        else:
            mean, cov = trajectory_product(prims, a, noise_var=1e-3)
        cov = cov + np.diag(np.repeat(obs, L))
        total += multivariate_normal(mean.T.reshape(-1), cov, allow_singular=False).logpdf(x.T.reshape(-1))
    assert table["log_likelihood"].iloc[0] == pytest.approx(total, rel=1e-6)
    assert table["n_folds"].iloc[0] == len(everyone)


def test_cross_validation_never_reads_the_heldout_demonstrations():
    ds = _synthetic_set(2, n=3)
    poisoned = DemonstrationSet(low=ds.low, high=ds.high, heldout=["not a demonstration"])
    a = cross_validate([ds], [DEFAULT_SETTINGS])["log_likelihood"].iloc[0]
    b = cross_validate([poisoned], [DEFAULT_SETTINGS])["log_likelihood"].iloc[0]
    assert a == b


def test_selection_returns_the_best_scored_setting_and_the_margins():
    ds = _synthetic_set(3, n=4)
    grid = {"n_basis": (5, 8), "cov_regularizer": (1e-3, 1e-1), "product": ("weight", "per_step")}
    res = select_settings([ds], grid)
    assert res["table"]["log_likelihood"].iloc[0] == res["table"]["log_likelihood"].max()
    assert res["table"]["label"].iloc[0] == res["best"].label()
    assert set(res["margins"]["setting"]) == set(grid) and (res["margins"]["delta"] >= 0).all()
    with pytest.raises(InputError, match="Parameter `grid`"):
        select_settings([ds], {"basis_count": (5,)})


def test_grids():
    assert len(settings_grid({"n_basis": (5, 8), "product": PRODUCTS})) == 6
    variants = one_at_a_time(DEFAULT_SETTINGS, {"n_basis": (8, 12), "product": PRODUCTS})
    assert variants[0] == ("center", DEFAULT_SETTINGS) and len(variants) == 4
