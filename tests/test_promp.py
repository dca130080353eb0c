"""Tests of tea_cosim.promp: basis, learning, rendering, conditioning, combination, blending, context."""

import doctest
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tea_cosim.promp as promp_module
from tea_cosim.errors import InputError, SolverError
from tea_cosim.promp import (
    ContextualProMP,
    ProMP,
    basis_centers,
    blend,
    combine,
    default_width,
    mean_combination,
    normalized_gaussian_basis,
    pad_to_length,
    phase_grid,
    shift_to_origin,
)

FAST = settings(max_examples=30, deadline=None)


def synthetic_demos(n=8, T=40, seed=0, scale=(0.02, 0.03, 1.0)):
    """Smooth pull-and-rotate shapes with per-demo amplitudes and a little noise, (n, T, 3)."""
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 1.0, T)
    amp = rng.normal(1.0, 0.15, (n, 3)) * np.asarray(scale)
    shape = np.stack([z**2, np.sin(0.5 * np.pi * z), 3 * z**2 - 2 * z**3], axis=1)
    return amp[:, None, :] * shape[None] + rng.normal(0.0, 1e-3, (n, T, 3)) * np.asarray(scale)


def random_promp(rng, n_basis=4, n_dofs=2, motion_time=20, diag=False):
    K = n_basis * n_dofs
    if diag:
        cov = np.diag(rng.uniform(0.1, 2.0, K))
    else:
        A = rng.normal(size=(K, K))
        cov = A @ A.T + 0.5 * np.eye(K)
    return ProMP(rng.normal(size=K), cov, n_basis=n_basis, n_dofs=n_dofs, motion_time=motion_time)


def test_doctests_pass():
    result = doctest.testmod(promp_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 10


# ----------------------------------------------------------------------------------------------- basis
class TestBasis:
    @FAST
    @given(n_basis=st.integers(2, 30), n_steps=st.integers(2, 120),
           width=st.one_of(st.none(), st.floats(1e-4, 2.0)))
    def test_rows_sum_to_one(self, n_basis, n_steps, width):
        phi = normalized_gaussian_basis(phase_grid(n_steps), n_basis, width)
        assert phi.shape == (n_steps, n_basis)
        assert np.all(phi >= 0)
        np.testing.assert_allclose(phi.sum(axis=1), 1.0, rtol=0, atol=1e-12)

    def test_far_outside_phases_stay_normalised(self):
        # Every unnormalised Gaussian underflows at z = 50 with a narrow width; the softmax must not give NaN.
        phi = normalized_gaussian_basis([-50.0, 0.5, 50.0], 10, width=1e-4)
        assert np.all(np.isfinite(phi))
        np.testing.assert_allclose(phi.sum(axis=1), 1.0)
        assert phi[0, 0] == pytest.approx(1.0) and phi[2, -1] == pytest.approx(1.0)

    def test_centres_and_default_width(self):
        np.testing.assert_allclose(basis_centers(5), [0.0, 0.25, 0.5, 0.75, 1.0])
        assert default_width(5) == pytest.approx(0.5 * 0.25**2)

    def test_peak_at_centre(self):
        phi = normalized_gaussian_basis(basis_centers(6), 6)
        assert np.all(np.argmax(phi, axis=1) == np.arange(6))

    @pytest.mark.parametrize("n_basis, match", [(1, "n_basis.*>= 2"), (2.5, "n_basis.*integer"), (True, "n_basis")])
    def test_bad_n_basis(self, n_basis, match):
        with pytest.raises(InputError, match=match):
            normalized_gaussian_basis([0.0, 1.0], n_basis)

    def test_bad_width_and_phase(self):
        with pytest.raises(InputError, match=r"Parameter `width`: must be finite and > 0"):
            normalized_gaussian_basis([0.0, 1.0], 5, width=-1.0)
        with pytest.raises(InputError, match=r"Parameter `phase`: values must be finite"):
            normalized_gaussian_basis([0.0, np.nan], 5)
        with pytest.raises(InputError, match=r"Parameter `motion_time`: must be >= 2"):
            phase_grid(1)


# ----------------------------------------------------------------------------------------------- learning
class TestFit:
    def test_trajectory_in_basis_span_is_reproduced_exactly(self):
        rng = np.random.default_rng(1)
        T, M, D, n = 30, 7, 3, 5
        phi = normalized_gaussian_basis(phase_grid(T), M)
        W = rng.normal(size=(n, D, M))
        demos = np.einsum("tm,ndm->ntd", phi, W)
        p = ProMP.fit(demos, n_basis=M, ridge=0.0)
        np.testing.assert_allclose(p.weight_mean, W.reshape(n, D * M).mean(axis=0), atol=1e-9)
        np.testing.assert_allclose(p.mean_trajectory(), demos.mean(axis=0), atol=1e-10)
        # eq. (7) plus the documented regulariser: 1e-3 x the mean weight variance of each DoF on its diagonal
        sample = np.cov(W.reshape(n, D * M), rowvar=False)
        reg = 1e-3 * np.repeat(np.diag(sample).reshape(D, M).mean(axis=1), M)
        np.testing.assert_allclose(p.weight_cov, sample + np.diag(reg), atol=1e-9)

    def test_attributes(self):
        demos = synthetic_demos(n=6, T=25)
        p = ProMP.fit(demos, n_basis=8, ridge=1e-5)
        assert (p.n_basis, p.n_dofs, p.motion_time, p.ridge) == (8, 3, 25, 1e-5)
        assert p.width == pytest.approx(default_width(8))
        assert p.weight_mean.shape == (24,) and p.weight_cov.shape == (24, 24)
        np.testing.assert_array_equal(p.weight_cov, p.weight_cov.T)
        assert np.linalg.eigvalsh(p.weight_cov).min() > 0
        assert not p.weight_mean.flags.writeable and not p.weight_cov.flags.writeable
        assert "ProMP(n_dofs=3" in repr(p)

    def test_cross_dof_covariance_is_kept(self):
        # y and theta_x move together in every demonstration: their weights must be correlated.
        p = ProMP.fit(synthetic_demos(n=10, T=30, scale=(1.0, 1.0, 1.0)) * [1, 0, 1] + [0, 0, 0], n_basis=5)
        block = p.weight_cov[:5, 10:]
        assert np.abs(block).max() > 1e-4

    def test_regulariser_is_unit_invariant(self):
        demos = synthetic_demos(n=6, T=30)
        scaled = demos * [1000.0, 1.0, 1.0]  # y in mm instead of m
        p, q = ProMP.fit(demos, n_basis=6), ProMP.fit(scaled, n_basis=6)
        s = np.repeat([1000.0, 1.0, 1.0], 6)
        np.testing.assert_allclose(q.weight_cov, p.weight_cov * np.outer(s, s), rtol=1e-7, atol=1e-18)

    def test_identical_demonstrations_give_a_valid_primitive(self):
        demo = synthetic_demos(n=1, T=20)[0]
        p = ProMP.fit(np.stack([demo, demo, demo]), n_basis=5)
        assert np.linalg.eigvalsh(p.weight_cov).min() > 0
        assert p.std_trajectory().max() < 1e-6

    def test_too_few_demonstrations(self):
        with pytest.raises(InputError, match=r"Parameter `trajectories`: need at least 2 demonstrations, got 1"):
            ProMP.fit(synthetic_demos(n=1), n_basis=5)

    def test_nan_in_demonstration(self):
        demos = synthetic_demos(n=3)
        demos[1, 4, 2] = np.nan
        with pytest.raises(InputError, match=r"Parameter `trajectories`: values must be finite.*\(1, 4, 2\)"):
            ProMP.fit(demos, n_basis=5)

    def test_mismatched_lengths_or_dofs(self):
        demos = synthetic_demos(n=3, T=20)
        with pytest.raises(InputError, match=r"differ in shape.*pad_to_length"):
            ProMP.fit([demos[0], demos[1][:15], demos[2]], n_basis=5)
        with pytest.raises(InputError, match=r"differ in shape"):
            ProMP.fit([demos[0], demos[1][:, :2]], n_basis=5)
        with pytest.raises(InputError, match=r"Parameter `trajectories`: expected a 3-D array"):
            ProMP.fit(demos[0], n_basis=5)

    def test_singular_ridge_system(self):
        with pytest.raises(SolverError, match=r"increase `ridge`"):
            ProMP.fit(synthetic_demos(n=3, T=4), n_basis=10, ridge=0.0)

    def test_bad_parameters(self):
        demos = synthetic_demos(n=3)
        with pytest.raises(InputError, match=r"Parameter `ridge`: must be finite and >= 0"):
            ProMP.fit(demos, ridge=-1.0)
        with pytest.raises(InputError, match=r"Parameter `cov_regularizer`: must be finite and > 0"):
            ProMP.fit(demos, cov_regularizer=0.0)

    def test_constructor_rejects_bad_covariance(self):
        with pytest.raises(InputError, match=r"Parameter `weight_cov`: must be symmetric positive definite"):
            ProMP(np.zeros(4), -np.eye(4), n_basis=2, n_dofs=2, motion_time=10)
        with pytest.raises(InputError, match=r"Parameter `weight_mean`: expected shape \(4\)"):
            ProMP(np.zeros(3), np.eye(4), n_basis=2, n_dofs=2, motion_time=10)


# ----------------------------------------------------------------------------------------------- rendering
class TestRendering:
    def test_trajectory_distribution_matches_explicit_basis(self):
        p = random_promp(np.random.default_rng(2), n_basis=4, n_dofs=3, motion_time=12)
        mean, cov = p.trajectory_distribution(noise_var=0.01)
        psi = p.basis()
        assert psi.shape == (36, 12)
        np.testing.assert_allclose(mean.T.reshape(-1), psi @ p.weight_mean)  # DoF-major
        np.testing.assert_allclose(cov, psi @ p.weight_cov @ psi.T + 0.01 * np.eye(36), atol=1e-12)
        np.testing.assert_allclose(p.std_trajectory(noise_var=0.01).T.reshape(-1), np.sqrt(np.diag(cov)))
        np.testing.assert_allclose(p.mean_trajectory(), mean)

    def test_render_at_any_motion_time(self):
        p = ProMP.fit(synthetic_demos(n=5, T=40), n_basis=8)
        short, long_ = p.mean_trajectory(11), p.mean_trajectory(90)
        assert short.shape == (11, 3) and long_.shape == (90, 3)
        np.testing.assert_allclose(short[[0, -1]], long_[[0, -1]])  # same phases 0 and 1
        np.testing.assert_allclose(short[5], p.mean_trajectory(21)[10])  # phase 0.5 both
        assert p.trajectory_distribution(7)[1].shape == (21, 21)
        assert p.step_covariances(9).shape == (9, 3, 3)

    def test_sample_statistics_and_reproducibility(self):
        p = random_promp(np.random.default_rng(3), n_basis=3, n_dofs=2, motion_time=10)
        s = p.sample(4000, random_state=np.random.default_rng(5))
        assert s.shape == (4000, 10, 2)
        mean, cov = p.trajectory_distribution()
        flat = s.transpose(0, 2, 1).reshape(4000, -1)
        np.testing.assert_allclose(flat.mean(axis=0), mean.T.reshape(-1), atol=0.15)
        np.testing.assert_allclose(np.cov(flat, rowvar=False), cov, atol=0.35 * np.abs(cov).max())
        np.testing.assert_array_equal(p.sample(3, 15, random_state=7), p.sample(3, 15, random_state=7))

    def test_bad_sample_arguments(self):
        p = random_promp(np.random.default_rng(3))
        with pytest.raises(InputError, match=r"Parameter `n_samples`: must be >= 1"):
            p.sample(0, random_state=1)
        with pytest.raises(InputError, match=r"Parameter `random_state`"):
            p.sample(2, random_state="seed")
        with pytest.raises(InputError, match=r"Parameter `noise_var`: must be finite and >= 0"):
            p.trajectory_distribution(noise_var=-1.0)
        with pytest.raises(InputError, match=r"Parameter `motion_time`: must be >= 2"):
            p.mean_trajectory(1)


# ----------------------------------------------------------------------------------------------- conditioning
class TestCondition:
    def test_tiny_variance_passes_through_the_via_point(self):
        p = ProMP.fit(synthetic_demos(n=8, T=41), n_basis=10)
        target = np.array([0.03, 0.02, 1.4])
        for where, step in [(40, 40), (0.5, 20), (13, 13)]:
            c = p.condition(where, target, 1e-12)
            np.testing.assert_allclose(c.mean_trajectory()[step], target, atol=1e-6)
            assert np.all(c.std_trajectory()[step] < 1e-5)
            assert c.motion_time == p.motion_time

    def test_condition_some_dofs_moves_correlated_ones(self):
        p = random_promp(np.random.default_rng(4), n_basis=4, n_dofs=2, motion_time=21)
        c = p.condition(10, 3.0, 1e-10, dofs=[1])
        assert c.mean_trajectory()[10, 1] == pytest.approx(3.0, abs=1e-6)
        assert c.mean_trajectory()[10, 0] != pytest.approx(p.mean_trajectory()[10, 0])
        # the posterior variance of the conditioned DoF cannot exceed the prior one
        assert np.all(c.std_trajectory()[:, 1] <= p.std_trajectory()[:, 1] + 1e-12)

    def test_large_variance_changes_little(self):
        p = random_promp(np.random.default_rng(4))
        c = p.condition(0.3, [5.0, 5.0], 1e12)
        np.testing.assert_allclose(c.weight_mean, p.weight_mean, atol=1e-8)

    def test_matches_gaussian_conditioning_in_trajectory_space(self):
        p = random_promp(np.random.default_rng(6), n_basis=3, n_dofs=2, motion_time=5)
        c = p.condition(2, [0.7], [[0.04]], dofs=[0])
        mean, cov = p.trajectory_distribution()
        i = 2  # DoF 0, step 2 in DoF-major order
        mu = mean.T.reshape(-1)
        expected = mu + cov[:, i] / (cov[i, i] + 0.04) * (0.7 - mu[i])
        np.testing.assert_allclose(c.mean_trajectory().T.reshape(-1), expected, atol=1e-10)
        exp_cov = cov - np.outer(cov[:, i], cov[i, :]) / (cov[i, i] + 0.04)
        np.testing.assert_allclose(c.trajectory_distribution()[1], exp_cov, atol=1e-10)

    @pytest.mark.parametrize("args, match", [
        ((1.5, [0.0, 0.0], 1e-3), r"phase must be in \[0, 1\]"),
        ((20, [0.0, 0.0], 1e-3), r"step must be in \[0, 19\]"),
        ((True, [0.0, 0.0], 1e-3), r"Parameter `phase_or_step`"),
        ((0.5, [0.0], 1e-3), r"Parameter `value`: expected 2 value"),
        ((0.5, [0.0, 0.0], 0.0), r"Parameter `var`: must be 2 variance\(s\) > 0"),
        ((0.5, [0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]), r"Parameter `var`: covariance must be positive definite"),
        ((0.5, [0.0, np.nan], 1e-3), r"Parameter `value`: values must be finite"),
    ])
    def test_bad_via_points(self, args, match):
        p = random_promp(np.random.default_rng(4))
        with pytest.raises(InputError, match=match):
            p.condition(*args)

    def test_bad_dofs(self):
        p = random_promp(np.random.default_rng(4))
        with pytest.raises(InputError, match=r"Parameter `dofs`: expected distinct indices in \[0, 1\]"):
            p.condition(0.5, [0.0], 1e-3, dofs=[2])
        with pytest.raises(InputError, match=r"Parameter `dofs`: expected distinct"):
            p.condition(0.5, [0.0, 0.0], 1e-3, dofs=[1, 1])


# ----------------------------------------------------------------------------------------------- serialisation
class TestSerialisation:
    def test_round_trip_through_json(self):
        p = ProMP.fit(synthetic_demos(n=5, T=25), n_basis=6)
        q = ProMP.from_dict(json.loads(json.dumps(p.to_dict())))
        np.testing.assert_array_equal(q.weight_mean, p.weight_mean)
        np.testing.assert_array_equal(q.weight_cov, p.weight_cov)
        assert (q.n_basis, q.n_dofs, q.width, q.ridge, q.motion_time) == (p.n_basis, p.n_dofs, p.width, p.ridge, 25)

    def test_bad_dicts(self):
        d = random_promp(np.random.default_rng(0)).to_dict()
        with pytest.raises(InputError, match=r"Parameter `data`: not a dict made by ProMP.to_dict"):
            ProMP.from_dict({**d, "kind": "other"})
        with pytest.raises(InputError, match=r"Parameter `data`: unsupported version"):
            ProMP.from_dict({**d, "version": 9})
        with pytest.raises(InputError, match=r"Parameter `data`: missing key\(s\) \['weight_cov'\]"):
            ProMP.from_dict({k: v for k, v in d.items() if k != "weight_cov"})
        with pytest.raises(InputError, match=r"Parameter `weight_cov`"):
            ProMP.from_dict({**d, "weight_cov": (-np.eye(8)).tolist()})


# ----------------------------------------------------------------------------------------------- combination
def information_form(primitives, alphas):
    """Reference eqs. (12), (13) written literally with inverses (test oracle only)."""
    prec = sum(a * np.linalg.inv(p.weight_cov) for p, a in zip(primitives, alphas))
    cov = np.linalg.inv(prec)
    mean = cov @ sum(a * np.linalg.inv(p.weight_cov) @ p.weight_mean for p, a in zip(primitives, alphas))
    return mean, cov


class TestCombine:
    def test_activation_one_zero_gives_the_first_primitive(self):
        low = ProMP.fit(synthetic_demos(n=9, T=70, seed=1), n_basis=12)
        high = ProMP.fit(2 * synthetic_demos(n=14, T=70, seed=2), n_basis=12)
        for a, expected in [((1.0, 0.0), low), ((0.0, 1.0), high)]:
            c = combine([low, high], a)
            np.testing.assert_array_equal(c.weight_mean, expected.weight_mean)
            np.testing.assert_allclose(c.weight_cov, expected.weight_cov, rtol=0, atol=1e-15)
            assert c.motion_time == 70

    @FAST
    @given(seed=st.integers(0, 10_000), a=st.floats(0.01, 0.99), n_copies=st.integers(2, 4))
    def test_combining_a_primitive_with_itself_gives_it_back(self, seed, a, n_copies):
        p = random_promp(np.random.default_rng(seed), n_basis=3, n_dofs=2)
        alphas = np.r_[a, np.full(n_copies - 1, (1 - a) / (n_copies - 1))]
        c = combine([p] * n_copies, alphas)
        np.testing.assert_allclose(c.weight_mean, p.weight_mean, atol=1e-9)
        np.testing.assert_allclose(c.weight_cov, p.weight_cov, rtol=1e-8, atol=1e-10)

    @FAST
    @given(mu=st.lists(st.floats(-5, 5), min_size=2, max_size=2), var=st.lists(st.floats(0.05, 5), min_size=2,
           max_size=2), a=st.floats(0.0, 1.0))
    def test_product_matches_scalar_closed_form(self, mu, var, a):
        # Diagonal covariances: every weight is an independent scalar Gaussian.
        ps = [ProMP(np.full(2, m), np.diag([v, v]), n_basis=2, n_dofs=1, motion_time=5) for m, v in zip(mu, var)]
        c = combine(ps, [a, 1 - a])
        prec = a / var[0] + (1 - a) / var[1]
        np.testing.assert_allclose(np.diag(c.weight_cov), 1 / prec, rtol=1e-10)
        np.testing.assert_allclose(c.weight_mean, (a * mu[0] / var[0] + (1 - a) * mu[1] / var[1]) / prec,
                                   rtol=1e-9, atol=1e-9)

    @FAST
    @given(seed=st.integers(0, 10_000), raw=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=4))
    def test_matches_information_form_and_is_order_free(self, seed, raw):
        if sum(raw) < 1e-3:
            raw = [1.0] + raw[1:]
        alphas = np.asarray(raw) / sum(raw)
        rng = np.random.default_rng(seed)
        ps = [random_promp(rng, n_basis=3, n_dofs=2) for _ in alphas]
        c = combine(ps, alphas)
        mean, cov = information_form([p for p, a in zip(ps, alphas) if a > 0], alphas[alphas > 0])
        np.testing.assert_allclose(c.weight_cov, cov, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(c.weight_mean, mean, rtol=1e-7, atol=1e-8)
        r = combine(ps[::-1], alphas[::-1])
        np.testing.assert_allclose(r.weight_mean, c.weight_mean, rtol=1e-8, atol=1e-9)
        assert np.linalg.eigvalsh(c.weight_cov).min() > 0

    def test_combined_motion_time_and_ridge(self):
        rng = np.random.default_rng(0)
        a, b = random_promp(rng, motion_time=25), random_promp(rng, motion_time=70)
        with pytest.raises(InputError, match=r"Parameter `motion_time`: .*different motion times \[25, 70\]"):
            combine([a, b], [0.5, 0.5])
        c = combine([a, b], [0.5, 0.5], motion_time=48)
        assert c.motion_time == 48 and c.mean_trajectory().shape == (48, 2) and c.ridge is None

    @pytest.mark.parametrize("alphas, match", [
        ([1.2, -0.2], r"Parameter `activations`: each must be in \[0, 1\]"),
        ([0.5, 0.6], r"Parameter `activations`: must sum to 1"),
        ([0.5, 0.5 + 1e-8], r"must sum to 1 \(within 1e-09\)"),
        ([1.0], r"Parameter `activations`: expected 2 activation"),
        ([np.nan, 1.0], r"Parameter `activations`: values must be finite"),
    ])
    def test_bad_activations(self, alphas, match):
        rng = np.random.default_rng(0)
        ps = [random_promp(rng), random_promp(rng)]
        with pytest.raises(InputError, match=match):
            combine(ps, alphas)
        with pytest.raises(InputError, match=match):
            mean_combination(ps, alphas)

    def test_incompatible_primitives(self):
        rng = np.random.default_rng(0)
        p = random_promp(rng, n_basis=4, n_dofs=2)
        with pytest.raises(InputError, match=r"primitive 1 has n_basis = 2, primitive 0 has 4"):
            combine([p, random_promp(rng, n_basis=2, n_dofs=4)], [0.5, 0.5])
        with pytest.raises(InputError, match=r"primitive 1 has n_dofs = 1"):
            combine([p, random_promp(rng, n_basis=4, n_dofs=1)], [0.5, 0.5])
        other = ProMP(p.weight_mean, p.weight_cov, n_basis=4, n_dofs=2, motion_time=20, width=0.3)
        with pytest.raises(InputError, match=r"primitive 1 has width = 0.3"):
            combine([p, other], [0.5, 0.5])
        with pytest.raises(InputError, match=r"Parameter `primitives`: expected a non-empty sequence"):
            combine(p, [1.0])
        with pytest.raises(InputError, match=r"item 1 is a str"):
            combine([p, "p"], [0.5, 0.5])

    def test_probabilistic_combination_favours_the_confident_primitive(self):
        low = ProMP.fit(synthetic_demos(n=9, T=40, seed=1), n_basis=8, cov_regularizer=1e-3)
        high = ProMP.fit(3 * synthetic_demos(n=14, T=40, seed=2), n_basis=8, cov_regularizer=1e-3)
        prob = combine([low, high], [0.5, 0.5]).mean_trajectory()[-1]
        mean = mean_combination([low, high], [0.5, 0.5]).mean_trajectory()[-1]
        # The high group varies 3x more, so the product is pulled towards the low primitive.
        assert np.all(np.abs(prob - low.mean_trajectory()[-1]) < np.abs(mean - low.mean_trajectory()[-1]))


class TestMeanCombination:
    def test_weighted_means_and_covariances(self):
        rng = np.random.default_rng(1)
        a, b = random_promp(rng), random_promp(rng)
        m = mean_combination([a, b], [0.25, 0.75])
        np.testing.assert_allclose(m.weight_mean, 0.25 * a.weight_mean + 0.75 * b.weight_mean)
        np.testing.assert_allclose(m.weight_cov, 0.25 * a.weight_cov + 0.75 * b.weight_cov)
        np.testing.assert_allclose(mean_combination([a, b], [1, 0]).weight_mean, a.weight_mean)
        assert m.motion_time == 20


class TestBlend:
    def test_constant_activation_gives_one_primitive(self):
        rng = np.random.default_rng(2)
        a, b = random_promp(rng, n_dofs=3), random_promp(rng, n_dofs=3)
        mean, cov = blend([a, b], np.tile([1.0, 0.0], (20, 1)), 20)
        np.testing.assert_allclose(mean, a.mean_trajectory())
        np.testing.assert_allclose(cov, a.step_covariances(), atol=1e-14)

    def test_time_varying_activation_switches_primitives(self):
        rng = np.random.default_rng(3)
        a, b = random_promp(rng), random_promp(rng)
        s = np.linspace(0.0, 1.0, 30)
        mean, cov = blend([a, b], np.c_[1 - s, s])
        np.testing.assert_allclose(mean[0], a.mean_trajectory(30)[0])
        np.testing.assert_allclose(mean[-1], b.mean_trajectory(30)[-1])
        assert cov.shape == (30, 2, 2)
        assert np.all(np.linalg.eigvalsh(cov) > 0)

    @FAST
    @given(seed=st.integers(0, 10_000))
    def test_per_step_scalar_closed_form(self, seed):
        rng = np.random.default_rng(seed)
        a, b = random_promp(rng, n_dofs=1), random_promp(rng, n_dofs=1)
        alpha = rng.uniform(0.05, 1.0, (20, 2))
        mean, cov = blend([a, b], alpha)
        va, vb = a.step_covariances()[:, 0, 0], b.step_covariances()[:, 0, 0]
        prec = alpha[:, 0] / va + alpha[:, 1] / vb
        np.testing.assert_allclose(cov[:, 0, 0], 1 / prec, rtol=1e-9)
        expected = (alpha[:, 0] * a.mean_trajectory()[:, 0] / va + alpha[:, 1] * b.mean_trajectory()[:, 0] / vb) / prec
        np.testing.assert_allclose(mean[:, 0], expected, rtol=1e-8, atol=1e-10)

    def test_bad_activation_functions(self):
        rng = np.random.default_rng(3)
        ps = [random_promp(rng), random_promp(rng)]
        alpha = np.full((20, 2), 0.5)
        bad = alpha.copy()
        bad[3] = 0.0
        with pytest.raises(InputError, match=r"Parameter `activation_functions`: row 3 has no activation > 0"):
            blend(ps, bad)
        with pytest.raises(InputError, match=r"Parameter `activation_functions`: expected 2 column"):
            blend(ps, np.full((20, 3), 0.5))
        with pytest.raises(InputError, match=r"each value must be in \[0, 1\]"):
            blend(ps, alpha * 3)
        with pytest.raises(InputError, match=r"Parameter `motion_time`: 25 does not match"):
            blend(ps, alpha, 25)


# ----------------------------------------------------------------------------------------------- preparation
class TestPreparation:
    def test_shift_to_origin(self):
        out = shift_to_origin([[1.0, -2.0, 0.5], [1.5, -1.0, 0.7]])
        np.testing.assert_allclose(out, [[0, 0, 0], [0.5, 1.0, 0.2]])
        np.testing.assert_allclose(shift_to_origin([3.0, 4.0]), [0.0, 1.0])

    def test_pad_to_length(self):
        out = pad_to_length([[0.0, 1.0], [2.0, 3.0]], 4)
        np.testing.assert_allclose(out, [[0, 1], [2, 3], [2, 3], [2, 3]])
        np.testing.assert_allclose(pad_to_length([1.0, 2.0], 2), [1.0, 2.0])
        with pytest.raises(InputError, match=r"Parameter `length`: 1 is shorter than the trajectory \(2 steps\)"):
            pad_to_length([1.0, 2.0], 1)
        with pytest.raises(InputError, match=r"Parameter `trajectory`: expected shape"):
            shift_to_origin(np.zeros((2, 2, 2)))
        with pytest.raises(InputError, match=r"Parameter `trajectory`: values must be finite"):
            pad_to_length([1.0, np.inf], 3)


# ----------------------------------------------------------------------------------------------- contextual
def contextual_demos(ks, seed=0, noise=0.0):
    """Demonstrations whose amplitude is linear in ln k and whose length grows with k."""
    rng = np.random.default_rng(seed)
    out = []
    for k in ks:
        T = int(round(10 + 8 * np.log(k / 40.0)))
        z = np.linspace(0, 1, T)
        amp = np.log(k) * np.array([0.01, 0.02, 0.3])
        out.append(amp * np.c_[z**2, z, 3 * z**2 - 2 * z**3] + rng.normal(0, noise, (T, 3)))
    return out


def basis_reconstruction(trajectory, n_basis):
    """Least-squares projection of a (T, D) trajectory on the basis (test oracle)."""
    phi = normalized_gaussian_basis(phase_grid(len(trajectory)), n_basis)
    w, *_ = np.linalg.lstsq(phi, trajectory, rcond=None)
    return phi @ w


class TestContextual:
    def test_conditioning_recovers_the_context_dependence(self):
        ks = np.geomspace(50, 1500, 12)
        cp = ContextualProMP.fit(contextual_demos(ks), ks, n_basis=8)
        assert cp.context_range == pytest.approx((50.0, 1500.0))
        # held-out stiffnesses: the weights are exactly linear in ln k, so conditioning interpolates exactly
        for k in (80.0, 300.0, 1200.0):
            truth = contextual_demos([k])[0]
            p = cp.condition(k, motion_time=len(truth))
            assert p.motion_time == len(truth) and p.n_dofs == 3
            np.testing.assert_allclose(p.mean_trajectory(), basis_reconstruction(truth, 8), rtol=0,
                                       atol=2e-3 * np.abs(truth).max())
            # the conditional covariance is smaller than the marginal one
            assert np.trace(p.weight_cov) < np.trace(cp.joint_cov[1:, 1:])

    def test_reference_motion_time_and_linear_context(self):
        ks = np.array([-1.0, 0.0, 1.0, 2.0])
        demos = [np.c_[np.linspace(0, k, 20)] for k in ks]
        cp = ContextualProMP.fit(demos, ks, n_basis=4, log_context=False)
        assert cp.reference_motion_time == 20 and not cp.log_context
        half, one = cp.condition(0.5).mean_trajectory(), cp.condition(1.0).mean_trajectory()
        np.testing.assert_allclose(half, 0.5 * one, atol=1e-3)
        np.testing.assert_allclose(one, basis_reconstruction(demos[2], 4), atol=2e-3)

    def test_bad_inputs(self):
        ks = np.array([100.0, 200.0, 400.0])
        demos = contextual_demos(ks)
        with pytest.raises(InputError, match=r"Parameter `trajectories`: need at least 2 demonstrations"):
            ContextualProMP.fit(demos[:1], ks[:1])
        with pytest.raises(InputError, match=r"Parameter `contexts`: expected shape \(n\)|expected shape \(3\)"):
            ContextualProMP.fit(demos, ks[:2])
        with pytest.raises(InputError, match=r"Parameter `contexts`: must be > 0 when log_context"):
            ContextualProMP.fit(demos, [-1.0, 2.0, 3.0])
        with pytest.raises(InputError, match=r"Parameter `contexts`: all equal"):
            ContextualProMP.fit(demos, [5.0, 5.0, 5.0])
        with pytest.raises(InputError, match=r"item 1 has 2 DoF\(s\), item 0 has 3"):
            ContextualProMP.fit([demos[0], demos[1][:, :2], demos[2]], ks)
        with pytest.raises(InputError, match=r"Parameter `trajectories\[2\]`: values must be finite"):
            ContextualProMP.fit([demos[0], demos[1], demos[2] * np.nan], ks)
        cp = ContextualProMP.fit(demos, ks, n_basis=4)
        with pytest.raises(InputError, match=r"Parameter `context`: must be > 0"):
            cp.condition(0.0)
        with pytest.raises(InputError, match=r"Parameter `context`: expected a single number"):
            cp.condition([1.0, 2.0])


def test_a_negligible_activation_is_flat_not_an_overflow():
    # found by hypothesis: an activation near the smallest double made C / a overflow to NaN
    rng = np.random.default_rng(3)
    a, b = random_promp(rng, n_basis=3, n_dofs=2), random_promp(rng, n_basis=3, n_dofs=2)
    for order in ((a, b), (b, a)):
        alphas = (1.0, 5e-324) if order[0] is a else (5e-324, 1.0)
        c = combine(list(order), alphas)
        np.testing.assert_allclose(c.weight_mean, a.weight_mean, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c.weight_cov, a.weight_cov, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("structure", ["per_dof", "diagonal"])
def test_covariance_structures_drop_what_they_say(structure):
    rng = np.random.default_rng(4)
    trajs = rng.normal(size=(6, 30, 3)).cumsum(axis=1)
    full = ProMP.fit(trajs, n_basis=4)
    reduced = ProMP.fit(trajs, n_basis=4, covariance=structure)
    np.testing.assert_allclose(reduced.weight_mean, full.weight_mean)
    C = reduced.weight_cov
    off = C - np.diag(np.diag(C))
    if structure == "diagonal":
        assert np.all(off == 0)
    else:
        blocks = np.kron(np.eye(3), np.ones((4, 4))).astype(bool)
        assert np.all(C[~blocks] == 0) and np.any(off[blocks] != 0)
    with pytest.raises(InputError, match="Parameter `covariance`: expected 'full', 'per_dof' or 'diagonal'"):
        ProMP.fit(trajs, n_basis=4, covariance="banded")
