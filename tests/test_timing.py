"""Tests of tea_cosim.timing: T(k) families, robust fits, bootstrap intervals, selection, activations."""

import doctest
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tea_cosim.timing as timing_module
from tea_cosim.errors import InputError, SolverError
from tea_cosim.timing import (
    FAMILIES,
    PAPER_LAW,
    ExtrapolationWarning,
    TimingModel,
    activations_for,
    fit_all,
    fit_timing,
    information_criterion,
    select_best,
)

FAST = settings(max_examples=30, deadline=None)

TRUTHS = {
    "linear": {"a": 0.04, "b": 25.0},
    "exponential": {"a": 20.0, "b": 0.0012},
    "logarithmic": {"a": 12.0, "b": -20.0},
    "unary_power": {"a": 3.0, "b": 0.45},
    "binomial_power": {"a": 14.3, "b": 0.275, "c": -18.6},
}


def synthetic(family, n=23, noise=0.8, seed=0):
    """Stiffnesses like the paper's two groups (9 low, 14 high) and noisy motion times from one family."""
    rng = np.random.default_rng(seed)
    k = np.r_[rng.uniform(40, 150, 9), rng.uniform(300, 1200, n - 9)]
    T = TimingModel(family, TRUTHS[family]).predict(k) + rng.normal(0, noise, n)
    return k, T


def test_doctests_pass():
    result = doctest.testmod(timing_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 5


class TestModel:
    def test_paper_law(self):
        assert PAPER_LAW.family == "binomial_power"
        assert dict(PAPER_LAW.coefficients) == {"a": 14.3, "b": 0.275, "c": -18.6}
        assert PAPER_LAW.predict(300.0) == pytest.approx(14.3 * 300.0**0.275 - 18.6)
        assert PAPER_LAW.formula == "T = 14.3 k^0.275 - 18.6"
        assert PAPER_LAW.k_range is None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            PAPER_LAW.predict(1e6)  # unknown range: never warns

    def test_predict_shapes(self):
        assert isinstance(PAPER_LAW.predict(100.0), float)
        out = PAPER_LAW.predict([100.0, 200.0])
        assert isinstance(out, np.ndarray) and out.shape == (2,)

    @pytest.mark.parametrize("k", [0.0, -3.0, [100.0, -1.0]])
    def test_predict_rejects_non_positive_stiffness(self, k):
        with pytest.raises(InputError, match=r"Parameter `k`: stiffness must be finite and > 0"):
            PAPER_LAW.predict(k)

    def test_predict_rejects_nan(self):
        with pytest.raises(InputError, match=r"Parameter `k`: values must be finite"):
            PAPER_LAW.predict(np.nan)

    def test_extrapolation_warns(self):
        m = TimingModel("linear", {"a": 0.1, "b": 3.0}, k_range=(50.0, 500.0))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert m.predict(100.0) == pytest.approx(13.0)
        with pytest.warns(ExtrapolationWarning, match=r"outside the fitted range 50..500 N/m"):
            assert m.predict(1000.0) == pytest.approx(103.0)
        with pytest.warns(ExtrapolationWarning):
            m.predict([10.0, 100.0])
        assert issubclass(ExtrapolationWarning, UserWarning)

    def test_predict_steps(self):
        assert PAPER_LAW.predict_steps(300.0) == 50
        with pytest.raises(InputError, match=r"Parameter `k`: the binomial_power law gives T = .* need >= 2"):
            PAPER_LAW.predict_steps(2.0)
        with pytest.raises(InputError, match=r"Parameter `k`: expected a single stiffness"):
            PAPER_LAW.predict_steps([1.0, 2.0])

    def test_validation(self):
        with pytest.raises(InputError, match=r"Parameter `family`: expected one of"):
            TimingModel("quadratic", {"a": 1.0})
        with pytest.raises(InputError, match=r"Parameter `coefficients`: family 'linear' needs \['a', 'b'\]"):
            TimingModel("linear", {"a": 1.0, "c": 2.0})
        with pytest.raises(InputError, match=r"Parameter `coefficients`: values must be finite"):
            TimingModel("linear", {"a": np.nan, "b": 2.0})
        with pytest.raises(InputError, match=r"Parameter `k_range`: expected \(min, max\)"):
            TimingModel("linear", {"a": 1.0, "b": 2.0}, k_range=(5.0, 1.0))
        m = TimingModel("linear", {"a": 1.0, "b": 2.0})
        with pytest.raises(TypeError):
            m.coefficients["a"] = 3.0  # read-only


class TestFit:
    @pytest.mark.parametrize("family", sorted(FAMILIES))
    def test_recovers_known_coefficients(self, family):
        k, T = synthetic(family, noise=0.3, seed=1)
        m = fit_timing(k, T, family, n_bootstrap=0)
        assert m.family == family and m.ci is None and m.n_points == 23 and m.loss == "soft_l1"
        assert m.k_range == pytest.approx((k.min(), k.max()))
        for name, truth in TRUTHS[family].items():
            # binomial power coefficients trade off against each other; the others are well identified
            rel = 0.35 if family == "binomial_power" else 0.05
            assert m.coefficients[name] == pytest.approx(truth, rel=rel), name
        assert m.mse == pytest.approx(np.mean((m.predict(k) - T) ** 2))
        assert m.mse < 0.3**2 * 1.6

    def test_power_law_data_selects_the_binomial_power(self):
        k, T = synthetic("binomial_power", noise=0.8, seed=2)
        models = fit_all(k, T, n_bootstrap=0)
        assert [m.family for m in models][0] == "binomial_power"
        assert sorted(m.family for m in models) == sorted(FAMILIES)
        assert all(a.mse <= b.mse for a, b in zip(models, models[1:]))
        assert select_best(k, T, n_bootstrap=0).family == "binomial_power"

    @pytest.mark.parametrize("family", ["unary_power", "linear", "logarithmic"])
    def test_bic_selects_the_generating_family(self, family):
        # By MSE the three-coefficient binomial power law always wins over the laws it nests;
        # BIC pays for the extra coefficient.
        k, T = synthetic(family, noise=0.8, seed=3)
        assert select_best(k, T, n_bootstrap=0, criterion="bic").family == family

    def test_bootstrap_interval_contains_truth(self):
        k, T = synthetic("binomial_power", noise=0.8, seed=4)
        m = fit_timing(k, T, "binomial_power", n_bootstrap=200, random_state=np.random.default_rng(7))
        assert m.confidence_level == 0.95 and m.n_bootstrap_failed == 0
        for name, truth in TRUTHS["binomial_power"].items():
            lo, hi = m.ci[name]
            assert lo < truth < hi, (name, lo, hi)
            assert lo < m.coefficients[name] < hi

    def test_bootstrap_is_reproducible(self):
        k, T = synthetic("unary_power", seed=5)
        a = fit_timing(k, T, "unary_power", n_bootstrap=60, random_state=11)
        b = fit_timing(k, T, "unary_power", n_bootstrap=60, random_state=11)
        assert dict(a.ci) == dict(b.ci)
        assert dict(a.ci) != dict(fit_timing(k, T, "unary_power", n_bootstrap=60, random_state=12).ci)

    def test_robust_loss_resists_outliers(self):
        k, T = synthetic("unary_power", noise=0.3, seed=6)
        T = T.copy()
        T[[2, 15]] += 25.0  # two mistimed demonstrations
        robust = fit_timing(k, T, "unary_power", n_bootstrap=0)
        plain = fit_timing(k, T, "unary_power", loss="linear", n_bootstrap=0)
        truth = TRUTHS["unary_power"]["b"]
        assert abs(robust.coefficients["b"] - truth) < abs(plain.coefficients["b"] - truth)

    def test_non_convergence_names_the_family(self, monkeypatch):
        class Failed:
            success, message = False, "The maximum number of function evaluations is exceeded."
            x = np.array([1.0, 0.0])
            fun = np.zeros(23)

        monkeypatch.setattr(timing_module, "least_squares", lambda *a, **kw: Failed())
        k, T = synthetic("exponential")
        with pytest.raises(SolverError, match=r"timing fit `exponential`: least_squares did not converge"):
            fit_timing(k, T, "exponential", n_bootstrap=0)

    def test_failed_bootstrap_refits_are_counted(self, monkeypatch):
        real = timing_module.least_squares
        calls = {"n": 0}

        def flaky(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] > 1 and calls["n"] % 5 == 0:
                raise ValueError("Residuals are not finite in the initial point.")
            return real(*args, **kwargs)

        monkeypatch.setattr(timing_module, "least_squares", flaky)
        k, T = synthetic("linear")
        m = fit_timing(k, T, "linear", n_bootstrap=50, random_state=0)
        assert m.n_bootstrap_failed == 10
        assert m.ci["a"][0] < m.coefficients["a"] < m.ci["a"][1]

    def test_binomial_power_bootstrap_refits_converge_within_the_evaluation_limit(self):
        # the default demonstrations' k and T (seed 0, rounded): with SciPy's default max_nfev, 16 of these
        # 30 refits stopped before converging (and the fit failed); the raised limit drops none
        k = np.array([47.5, 32.2, 48.7, 31.8, 85.2, 96.5, 58.8, 97.2, 69.3, 429.3, 434.1, 449.0, 349.0, 780.7,
                      489.4, 581.5, 498.9, 495.2, 347.0, 504.5, 479.3, 537.7, 420.9])
        T = np.array([35, 31, 36, 29, 34, 34, 41, 34, 29, 68, 43, 45, 58, 54, 47, 50, 80, 54, 59, 69, 85, 53, 47.0])
        fits = fit_all(k, T, families=["binomial_power"], n_bootstrap=30, random_state=0)
        assert fits[0].n_bootstrap_failed <= 1
        assert fits.n_bootstrap_failed == {"binomial_power": fits[0].n_bootstrap_failed} and fits.failures == []

    def test_too_many_failed_bootstrap_refits(self, monkeypatch):
        real = timing_module.least_squares
        calls = {"n": 0}

        def mostly_failing(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] > 1:
                raise ValueError("boom")
            return real(*args, **kwargs)

        monkeypatch.setattr(timing_module, "least_squares", mostly_failing)
        k, T = synthetic("linear")
        with pytest.raises(SolverError, match=r"timing fit `linear`: 20 of 20 bootstrap refits did not converge"):
            fit_timing(k, T, "linear", n_bootstrap=20, random_state=0)

    @pytest.mark.parametrize("kwargs, match", [
        ({"k": [10.0, -1.0, 30.0, 40.0]}, r"Parameter `k`: stiffness must be finite and > 0, got -1.0"),
        ({"k": [10.0, 0.0, 30.0, 40.0]}, r"Parameter `k`: stiffness must be finite and > 0"),
        ({"T": [1.0, 2.0, 3.0]}, r"Parameter `T`: expected 4 motion times"),
        ({"T": [1.0, np.nan, 3.0, 4.0]}, r"Parameter `T`: values must be finite"),
        ({"k": [10.0, 20.0, 30.0], "T": [1.0, 2.0, 3.0]}, r"Parameter `k`: the binomial_power family needs at least 4"),
        ({"k": [10.0, 10.0, 10.0, 10.0]}, r"Parameter `k`: all stiffnesses are equal"),
        ({"loss": "l2"}, r"Parameter `loss`: expected one of"),
        ({"f_scale": 0.0}, r"Parameter `f_scale`: must be finite and > 0"),
        ({"n_bootstrap": -1}, r"Parameter `n_bootstrap`: expected an integer >= 0"),
        ({"family": "cubic"}, r"Parameter `family`: expected one of"),
        ({"confidence_level": 1.5}, r"Parameter `confidence_level`: must be in \(0, 1\)"),
        ({"random_state": "x"}, r"Parameter `random_state`"),
    ])
    def test_bad_input(self, kwargs, match):
        args = {"k": [10.0, 20.0, 30.0, 40.0], "T": [5.0, 9.0, 12.0, 14.0], "family": "binomial_power",
                "n_bootstrap": 0}
        args.update(kwargs)
        with pytest.raises(InputError, match=match):
            fit_timing(**args)

    def test_bad_selection_arguments(self):
        k, T = synthetic("linear")
        with pytest.raises(InputError, match=r"Parameter `criterion`: expected 'mse', 'aic' or 'bic'"):
            select_best(k, T, criterion="r2", n_bootstrap=0)
        with pytest.raises(InputError, match=r"Parameter `families`: expected at least one family"):
            fit_all(k, T, families=[])
        with pytest.raises(InputError, match=r"Parameter `family`: expected one of"):
            fit_all(k, T, families=["linear", "spline"])
        with pytest.raises(InputError, match=r"Parameter `model`: expected a fitted TimingModel"):
            information_criterion(PAPER_LAW)
        m = fit_timing(k, T, "linear", n_bootstrap=0)
        with pytest.raises(InputError, match=r"Parameter `criterion`: expected 'aic' or 'bic'"):
            information_criterion(m, "hqc")
        assert information_criterion(m, "aic") < information_criterion(m, "bic")


class TestActivations:
    def test_end_points_and_midpoint(self):
        T1, T2 = PAPER_LAW.predict(80.0), PAPER_LAW.predict(900.0)
        assert activations_for(80.0, PAPER_LAW, T1, T2) == pytest.approx((1.0, 0.0))
        assert activations_for(900.0, PAPER_LAW, T1, T2) == pytest.approx((0.0, 1.0))
        k_mid = ((0.5 * (T1 + T2) + 18.6) / 14.3) ** (1 / 0.275)
        assert activations_for(k_mid, PAPER_LAW, T1, T2) == pytest.approx((0.5, 0.5))

    @FAST
    @given(k=st.floats(80.0, 900.0))
    def test_eqs_15_16(self, k):
        T1, T2 = PAPER_LAW.predict(80.0), PAPER_LAW.predict(900.0)
        a1, a2 = activations_for(k, PAPER_LAW, T1, T2)
        T = PAPER_LAW.predict(k)
        assert a1 == pytest.approx((T2 - T) / (T2 - T1))
        assert a2 == pytest.approx((T - T1) / (T2 - T1))
        assert a1 + a2 == pytest.approx(1.0, abs=1e-12)

    def test_outside_range_clips_and_warns(self):
        T1, T2 = PAPER_LAW.predict(80.0), PAPER_LAW.predict(900.0)
        with pytest.warns(ExtrapolationWarning, match=r"activations clipped to \[0, 1\]"):
            assert activations_for(5000.0, PAPER_LAW, T1, T2) == (0.0, 1.0)
        with pytest.warns(ExtrapolationWarning):
            assert activations_for(20.0, PAPER_LAW, T1, T2) == (1.0, 0.0)

    def test_array_input(self):
        a1, a2 = activations_for([100.0, 500.0], PAPER_LAW, PAPER_LAW.predict(80.0), PAPER_LAW.predict(900.0))
        assert a1.shape == (2,) and np.allclose(a1 + a2, 1.0)

    def test_bad_input(self):
        with pytest.raises(InputError, match=r"Parameter `T2`: must differ from T1"):
            activations_for(100.0, PAPER_LAW, 40.0, 40.0)
        with pytest.raises(InputError, match=r"Parameter `k`: stiffness must be finite and > 0"):
            activations_for(-5.0, PAPER_LAW, 30.0, 60.0)
        with pytest.raises(InputError, match=r"Parameter `timing_model`: expected a TimingModel"):
            activations_for(100.0, lambda k: k, 30.0, 60.0)
        with pytest.raises(InputError, match=r"Parameter `T1`: values must be finite"):
            activations_for(100.0, PAPER_LAW, np.nan, 60.0)
