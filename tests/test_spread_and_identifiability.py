"""The operator's spread of taught branches, the pooled objective, and how far one teaching pins the law's exponent."""

import json
from dataclasses import replace

import numpy as np
import pytest

from tea_cosim import calibration
from tea_cosim.calibration import POOLED_TERMS, exponent_identifiability, objective_terms
from tea_cosim.errors import InputError
from tea_cosim.population import LeafPopulation
from tea_cosim.teacher import SPREADS, SimulatedTeacher
from tea_cosim.world import World, get_world


# ---------------------------------------------------------------------------------------------- strata
def test_strata_are_equally_likely_and_span_the_band():
    pop = LeafPopulation()
    edges = pop.stratum_edges(5, 30.0, 110.0)
    assert edges.shape == (6,) and edges[0] == 30.0 and edges[-1] == 110.0
    assert np.all(np.diff(edges) > 0)
    # an independent draw falls about equally into each stratum
    k = np.array([leaf.stiffness for leaf in pop.draw(6000, random_state=11)])
    inside = k[(k >= 30.0) & (k <= 110.0)]
    share = np.histogram(inside, bins=edges)[0] / inside.size
    np.testing.assert_allclose(share, 0.2, atol=0.04)


def test_strata_depend_only_on_the_population():
    pop = LeafPopulation()
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    a = pop.stratum_edges(4, 40.0, 300.0)
    assert rng.bit_generator.state == before  # no caller's stream is used
    np.testing.assert_array_equal(a, LeafPopulation().stratum_edges(4, 40.0, 300.0))
    assert not np.array_equal(a, LeafPopulation(k_max=800.0).stratum_edges(4, 40.0, 300.0))


@pytest.mark.parametrize("args, match", [
    ((0, 30.0, 110.0), "Parameter `n`"),
    ((3, 110.0, 30.0), "Parameter `k_low`"),
    ((3, 5000.0, 9000.0), "rarely reaches"),
])
def test_strata_bad_input(args, match):
    with pytest.raises(InputError, match=match):
        LeafPopulation().stratum_edges(*args)


def test_a_stratified_teacher_draws_one_demonstration_per_stratum(cosim, monkeypatch):
    pop = LeafPopulation()
    asked = []
    draw = LeafPopulation.draw_in_range

    def recording(self, n, k_low, k_high, random_state=None, max_tries=100000):
        asked.append((k_low, k_high))
        return draw(self, n, k_low, k_high, random_state, max_tries)

    monkeypatch.setattr(LeafPopulation, "draw_in_range", recording)
    teacher = SimulatedTeacher(population=pop, measure=lambda c, leaf, rng: leaf["branchStiffness"], random_state=0)
    demos, lost = teacher.teach(cosim, 3, 30.0, 110.0, random_state=1, spread="stratified", max_attempts_per_demo=20)
    edges = pop.stratum_edges(3, 30.0, 110.0)
    assert len(demos) == 3
    # every leaf tried for demonstration i (replacements included) comes from stratum i, in order
    strata = [int(np.searchsorted(edges, lo, side="right")) - 1 for lo, _ in asked]
    assert strata == sorted(strata) and set(strata) == {0, 1, 2} and len(asked) == 3 + lost
    for (lo, hi), i in zip(asked, strata):
        assert (lo, hi) == pytest.approx((edges[i], edges[i + 1]))
    for i, d in enumerate(demos):
        assert edges[i] <= d.stiffness <= edges[i + 1]


def test_spread_bad_values(cosim):
    assert SPREADS == ("random", "stratified")
    with pytest.raises(InputError, match="Parameter `spread`"):
        SimulatedTeacher(random_state=0).teach(cosim, 1, 30.0, 110.0, spread="even")
    with pytest.raises(InputError, match="Parameter `spread`"):
        World(name="w", spread="even")


def test_worlds_stored_before_the_spread_draw_at_random(tmp_path):
    data = get_world("calibrated").to_dict()
    data.pop("spread")
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    assert get_world(str(path)).spread == "random"
    assert get_world("calibration_start").spread == "stratified"


# ------------------------------------------------------------------------------------------- objective
def test_the_objective_pools_the_seeds_and_does_not_depend_on_workers(cosim):
    small = replace(get_world("calibrated"), n_low=3, n_high=3, n_mid=2)
    serial = objective_terms(small, seeds=(0, 1), cosim=cosim, n_mechanisms=0)
    parallel = objective_terms(small, seeds=(0, 1), n_mechanisms=0, workers=2)
    assert serial == parallel
    assert set(POOLED_TERMS) <= set(serial) and all(v >= 0 for v in serial.values())
    with pytest.raises(InputError, match="Parameter `workers`"):
        objective_terms(small, seeds=(0,), cosim=cosim, workers=0)


def test_the_stored_fit_says_how_to_repeat_it():
    prov = get_world("calibrated").provenance
    rerun = prov["rerun"]
    assert rerun.startswith("tea-cosim calibrate --base ")
    for name in prov["free_parameters"]:
        assert name in rerun
    assert f"--random-state {prov['random_state']}" in rerun and f"--evaluations {prov['max_evaluations']}" in rerun
    base = rerun.split("--base ")[1].split()[0]
    get_world(base)  # the fit's starting world can be named


def test_cli_calibrate_refuses_an_unknown_free_parameter(capsys):
    from tea_cosim.cli import main

    assert main(["calibrate", "--free", "teacher__rotation_rate", "teacher__nonsense", "--evaluations", "1"]) != 0
    assert "teacher__nonsense" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------- identifiability
def test_an_exact_law_is_always_recovered_and_scatter_loses_it():
    k = np.geomspace(20, 500, 33)
    law = 14.3 * k**0.275 - 18.6
    assert exponent_identifiability(k, law, n_synthetic=20)["share_in_band"] == 1.0
    rng = np.random.default_rng(0)
    noisy = law * (1 + 0.2 * rng.standard_normal(k.size))
    out = exponent_identifiability(k, noisy, n_synthetic=100, random_state=1)
    assert 0.0 < out["share_in_band"] < 0.8 and out["relative_scatter"] == pytest.approx(0.2, abs=0.07)
    lo, mid, hi = out["b_quantiles"]
    assert lo < 0.275 < hi and out["n_converged"] > 90
    again = exponent_identifiability(k, noisy, n_synthetic=100, random_state=1)
    np.testing.assert_array_equal(out.pop("b"), again.pop("b"))
    assert out == again


@pytest.mark.parametrize("k, T, match", [
    (np.ones(3), np.ones(3), "Parameter `k`"),
    (np.arange(1.0, 6.0), np.ones(4), "Parameter `k`"),
    (np.array([1.0, 2.0, np.nan, 4.0]), np.ones(4), "finite"),
    (np.array([-1.0, 2.0, 3.0, 4.0]), np.ones(4), "finite and > 0"),
])
def test_identifiability_bad_input(k, T, match):
    with pytest.raises(InputError, match=match):
        exponent_identifiability(k, T)


def test_noise_scaling_keeps_the_rest_of_the_sensor_model():
    from tea_cosim.robot import ForceSensing, Jaco2
    from tea_cosim.stiffness import _arm_with_noise

    arm = Jaco2(sensing=ForceSensing(noise_std=0.05, model_mass_ratio=0.9, compensate_inertia=False), random_state=0)
    noisy = _arm_with_noise(arm, 3.0).sensing
    np.testing.assert_allclose(noisy.noise_std, 0.15)
    assert (noisy.model_mass_ratio, noisy.compensate_inertia) == (0.9, False)
    np.testing.assert_array_equal(noisy.bias_std, arm.sensing.bias_std)


def test_the_module_lists_what_it_adds():
    assert {"exponent_identifiability", "POOLED_TERMS"} <= set(calibration.__all__)


@pytest.mark.slow
def test_the_stored_fit_starts_where_its_rerun_starts():
    """The rerun command's first evaluation (the starting world itself) gives the stored history's first objective."""
    from tea_cosim.calibration import _vector_to_world, FREE_PARAMETERS

    prov = get_world("calibrated").provenance
    start = get_world(prov["base"])
    free = [p for p in FREE_PARAMETERS if p.name in prov["free_parameters"]]
    x0 = [float(np.log(min(max(start.get_parameter(p.name), p.bounds[0]), p.bounds[1]))) if p.log else
          min(max(start.get_parameter(p.name), p.bounds[0]), p.bounds[1]) for p in free]
    world, _ = _vector_to_world(start, x0, free)
    terms = objective_terms(world, seeds=prov["seeds"], workers=2)
    assert sum(v * v for v in terms.values()) == pytest.approx(prov["history"][0], abs=2e-6)


def test_the_exponent_figure_draws_the_band_the_paper_and_each_teaching():
    import matplotlib

    matplotlib.use("Agg")
    from tea_cosim.world_figures import exponent_figure

    k = np.geomspace(20, 500, 33)
    noisy = (14.3 * k**0.275 - 18.6) * (1 + 0.15 * np.random.default_rng(2).standard_normal(k.size))
    ident = exponent_identifiability(k, noisy, n_synthetic=30, random_state=0)
    fig = exponent_figure(ident, {0: 0.27, 4: 0.61})
    ax = fig.axes[0]
    xs = sorted(round(float(line.get_xdata()[0]), 3) for line in ax.lines if len(line.get_xdata()))
    assert xs == [0.27, 0.275, 0.61]
    assert f"{100 * ident['share_in_band']:.0f} %" in ax.get_title()


def test_the_readme_gives_the_stored_fits_rerun_command():
    from pathlib import Path

    readme = Path(__file__).resolve().parents[1] / "README.md"
    text = " ".join(readme.read_text().replace("\\\n", " ").split())
    rerun = get_world("calibrated").provenance["rerun"]
    core = rerun.split(" --out ")[0].replace("tea-cosim calibrate", "").strip()
    head, seeds = core.split(" --seeds ")
    assert head in text and seeds.split(" --evaluations")[0] in text
    assert "--evaluations " + rerun.split("--evaluations ")[1].split()[0] in text


@pytest.mark.parametrize("make", [
    lambda: __import__("tea_cosim.errors", fromlist=["x"]).FMICallError("fmi2DoStep", 3, 1.5, "diverged"),
    lambda: __import__("tea_cosim.stiffness", fromlist=["x"]).StiffnessMeasurementError("leaf tore", "torn"),
    lambda: __import__("tea_cosim.cosim", fromlist=["x"]).CoSimulationError("stopped", record={"n": 1}),
    lambda: InputError("Parameter `k`: must be > 0"),
])
def test_errors_cross_process_boundaries(make):
    """Worker processes (Dask, the calibration's pool) send errors back pickled: they must come back whole."""
    import pickle

    err = make()
    again = pickle.loads(pickle.dumps(err))
    assert type(again) is type(err) and str(again) == str(err)
    for name in ("call", "status", "time", "message", "reason", "record"):
        if hasattr(err, name):
            assert getattr(again, name) == getattr(err, name)


def test_a_leaf_that_cannot_be_measured_is_replaced_not_fatal(cosim):
    from tea_cosim.stiffness import StiffnessMeasurementError

    calls = []

    def measure(c, leaf, rng):
        calls.append(leaf["branchStiffness"])
        if len(calls) == 1:
            raise StiffnessMeasurementError("the force change drowned in the noise", "no force change")
        return leaf["branchStiffness"]

    teacher = SimulatedTeacher(population=LeafPopulation(), measure=measure, random_state=0)
    demos, lost = teacher.teach(cosim, 1, 30.0, 110.0, random_state=2, max_attempts_per_demo=5)
    assert len(demos) == 1 and lost >= 1 and len(calls) == 1 + lost
    assert demos[0].stiffness == calls[-1]
