"""The study's figures: each function takes what the package computes and returns a Figure of the data given."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from tea_cosim import experiment as ex, figures, statistics as st  # noqa: E402
from tea_cosim.errors import InputError  # noqa: E402
from tea_cosim.paper import PAPER_LAW  # noqa: E402


def drawn(fig):
    """Render (catching errors that only drawing shows) and check the figure was not left with pyplot."""
    assert isinstance(fig, Figure)
    fig.canvas.draw()
    assert plt.get_fignums() == []
    return fig


def line_data(ax):
    return [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]


@pytest.fixture(scope="module")
def trials(model):
    return ex.run_trials(model, 4, seed=3)


# ----------------------------------------------------------------------------------------- 00: the plant
class TestPlant:
    def test_force_against_lift_draws_one_curve_per_stiffness(self):
        z = np.linspace(0, 0.004, 9)
        fz = np.outer([50.0, 200.0, 500.0], z)
        ax = drawn(figures.force_against_lift({"z": z, "Fz": fz}, [50.0, 200.0, 500.0])).axes[0]
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["k = 50 N/m", "k = 200 N/m", "k = 500 N/m"]
        assert np.allclose(line_data(ax)[2], fz[2])
        np.testing.assert_allclose(ax.get_lines()[0].get_xdata(), z * 1e3)

    def test_pull_at_break(self):
        ax = drawn(figures.pull_at_break({"rotation": [0.0, 0.8], "pull": [7.5, 6.0]})).axes[0]
        assert np.allclose(line_data(ax)[0], [7.5, 6.0])
        with pytest.raises(InputError, match="Parameter `brk`: missing \\['pull'\\]"):
            figures.pull_at_break({"rotation": [0.0]})

    def test_outcome_maps_one_panel_per_stiffness(self):
        grid = np.array([[0, 1], [2, 0]])
        fig = drawn(figures.outcome_maps({80.0: grid, 800.0: grid.T}, [0.0, 2.0], [-0.03, 0.01]))
        assert [a.get_title() for a in fig.axes] == ["k = 80 N/m", "k = 800 N/m"]
        np.testing.assert_array_equal(fig.axes[1].images[0].get_array(), grid.T)

    def test_vertical_pull_titles_the_first_event(self):
        t = np.arange(5) * 0.5
        flags = np.array([0, 0, 0, 1, 1], dtype=bool)
        vp = {"time": t, "Fz": -t, "slip": t / 100, "detached": np.zeros(5, bool), "torn": np.zeros(5, bool),
              "pulledOut": flags}
        fig = drawn(figures.vertical_pull(vp, grip_length=0.01))
        assert fig._suptitle.get_text() == "vertical pull: pulledOut at t = 1.50 s"
        assert np.allclose(line_data(fig.axes[0])[0], t)  # the pull is -Fz


# ----------------------------------------------------------------------------------------- 01: stiffness
class TestStiffness:
    def test_tracking_loop_response(self):
        design = {"kp": 12.7, "servo_time_constant": 0.03, "dt": 0.01, "delay_steps": 1, "phase_margin_deg": 60.0,
                  "gain_margin_db": 15.1, "bandwidth_hz": 3.47}
        fig = drawn(figures.tracking_loop_response(design))
        assert len(fig.axes) == 3 and "kp = 12.70" in fig.axes[0].get_title()
        step = line_data(fig.axes[2])[0]
        assert step[0] == pytest.approx(0.0) and step[-1] == pytest.approx(1.0, abs=0.02)  # a type-1 loop

    def test_measurement_traces(self, cosim):
        from tea_cosim.stiffness import StiffnessProcedure, measure_stiffness

        m = measure_stiffness(cosim, {"branchStiffness": 800.0}, random_state=np.random.default_rng(0))
        fig = drawn(figures.measurement_traces([m], StiffnessProcedure()))
        assert len(fig.axes) == 2 and f"measured {m.stiffness:.0f}" in fig.axes[0].get_title()
        with pytest.raises(InputError, match="Parameter `measurements`"):
            figures.measurement_traces([], StiffnessProcedure())

    def test_measured_against_true_splits_force_limited_lifts(self):
        k = np.array([50.0, 300.0, 900.0])
        pop = {"true_stiffness": k, "stiffness": k * 1.02, "standard_error": k * 0.01,
               "relative_error": np.full(3, 0.02), "force_limited": np.array([False, True, True])}
        ax = drawn(figures.measured_against_true(pop)).axes[0]
        full, limited = ax.containers[:2]
        assert len(full.lines[0].get_xdata()) == 1 and len(limited.lines[0].get_xdata()) == 2

    def test_averaging_error_and_its_inverse_square_root_law(self):
        T = np.array([0.25, 1.0, 4.0])
        rms = np.array([[0.2, 0.1], [0.1, 0.05], [0.05, 0.025]])[:, None, :]
        by_time = {"averaging_time": T, "true_stiffness": np.array([50.0, 500.0]), "rms_error_by_branch": rms,
                   "force_noise": np.array([0.1])}
        by_noise = {"noise_scale": np.array([0.0, 1.0]), "force_noise": np.array([0.0, 0.1]),
                    "rms_error_by_branch": np.array([[[0.01, 0.005], [0.1, 0.05]]])}
        ax = drawn(figures.averaging_error(by_time, by_noise)).axes[0]
        law = line_data(ax)[2]  # the first branch's 1/sqrt(T) line through its 1 s point, in percent
        np.testing.assert_allclose(law, 100 * 0.1 * np.sqrt(1.0 / T))

    def test_motion_time_error(self):
        dT = figures.motion_time_error(PAPER_LAW, [50.0, 500.0], [[0.1, 0.02], [0.0, 0.0]])
        assert dT.shape == (2, 2) and np.all(dT[1] == 0)
        assert dT[0, 0] == pytest.approx(PAPER_LAW.predict(55.0) - PAPER_LAW.predict(50.0))
        with pytest.raises(InputError, match="Parameter `relative_errors`"):
            figures.motion_time_error(PAPER_LAW, [50.0, 500.0], [0.1, 0.2])
        with pytest.raises(InputError, match="Parameter `stiffnesses`"):
            figures.motion_time_error(PAPER_LAW, [-5.0], [[0.1]])
        by_time = {"averaging_time": [0.5, 1.0], "procedure_time": [2.5, 3.5], "true_stiffness": [50.0, 500.0]}
        ax = drawn(figures.motion_time_error_figure(by_time, np.array([[2.0, 1.0], [1.0, 0.5]]), PAPER_LAW)).axes[0]
        assert np.allclose(line_data(ax)[1], [1.0, 0.5])


# ---------------------------------------------------------------------------------- 02 and 03: learning
class TestLearning:
    def test_motion_time_fits_best_law_drawn_thickest(self, demo_set):
        from tea_cosim.timing import fit_all

        learning = [*demo_set.low, *demo_set.high]
        fits = fit_all([d.stiffness for d in learning], [d.motion_time for d in learning], n_bootstrap=0)
        ax = drawn(figures.motion_time_fits(demo_set, fits)).axes[0]
        widths = [line.get_linewidth() for line in ax.get_lines()[2:2 + len(fits)]]
        assert widths[0] == 2 and all(w == 1 for w in widths[1:])
        with pytest.raises(InputError, match="Parameter `fits`"):
            figures.motion_time_fits(demo_set, [])

    def test_primitives_and_motions(self, model):
        k = float(np.sqrt(model.k1 * model.k2))
        fig = drawn(figures.primitives_and_motions(model, k, ["probabilistic", "non_probabilistic"]))
        from tea_cosim.motion import generate

        drawn_z = line_data(fig.axes[1])[2]  # after the two primitives' means: the probabilistic motion's z
        np.testing.assert_allclose(drawn_z, generate(model, k, "probabilistic").positions[:, 1])

    def test_final_displacement_against_time(self, model, demo_set):
        fig = drawn(figures.final_displacement_against_time(model, demo_set.heldout, ["probabilistic"]))
        taught = fig.axes[2].get_lines()[0]
        assert len(taught.get_xdata()) == len(demo_set.heldout)

    def test_regularizer_sensitivity(self):
        study = pd.DataFrame({"method": ["a", "a", "b", "b"], "cov_regularizer": [1e-3, 1.0] * 2,
                              "RY [m]": [1, 2, 3, 4], "RZ [m]": [1, 1, 1, 1], "RθX [rad]": [0.5, 0.4, 0.3, 0.2]})
        fig = drawn(figures.regularizer_sensitivity(study))
        assert np.allclose(line_data(fig.axes[0])[1], [3, 4])
        with pytest.raises(InputError, match="missing columns"):
            figures.regularizer_sensitivity(study.drop(columns="RZ [m]"))


# ---------------------------------------------------------------------------------- 04: the experiment
class TestExperiment:
    def test_outcome_counts_write_the_counts(self, trials):
        counts = st.outcome_table(trials)
        fig = drawn(figures.outcome_counts(counts))
        written = sorted(int(t.get_text()) for t in fig.axes[0].texts)
        assert written == sorted(int(v) for v in counts[list(st.OUTCOMES)].to_numpy().ravel() if v > 0)
        assert "The paper's Fig. 8" in fig.axes[1].texts[0].get_text()

    def test_outcome_against_stiffness(self, trials, model):
        fig = drawn(figures.outcome_against_stiffness(trials, model.k1, model.k2))
        assert sum(len(c.get_offsets()) for c in fig.axes[0].collections) == len(trials)
        with pytest.raises(InputError, match="not in the table"):
            figures.outcome_against_stiffness(trials, model.k1, model.k2, ["probabilistic", "nonsense"])

    def test_trial_trajectories_and_arm_motion(self, trials, model):
        pick = st.representative_trial(trials, np.sqrt(model.k1 * model.k2))
        shown = ex.run_trial(model, int(pick["leaf"]), strategies=[pick["strategy"]], seed=3)
        fig = drawn(figures.trial_trajectories(model, shown))
        rec = shown.records[pick["strategy"]].data
        np.testing.assert_allclose(line_data(fig.axes[1])[3], rec["pose_z"])  # the hand's actual z
        arm = drawn(figures.arm_motion(rec, n_instants=3))
        assert arm.axes[0].name == "3d" and len(arm.axes[1].get_lines()) == 1 + 3
        both = ex.run_trial(model, 0, strategies=["probabilistic", "z"], seed=3)
        with pytest.raises(InputError, match="one strategy"):
            figures.trial_trajectories(model, both)

    def test_rates_with_their_intervals(self, trials, model):
        rates = st.outcome_rates(trials)
        ax = drawn(figures.monte_carlo_rates(rates)).axes[0]
        heights = sorted(round(p.get_height(), 9) for p in ax.patches)
        assert heights == sorted(round(100 * r, 9) for r in rates["rate"])
        bands = st.stiffness_outcomes(trials, bins=[1.0, 1e3, 1e5])
        fig = drawn(figures.rates_by_stiffness(bands, model.k1, model.k2))
        assert [a.get_title() for a in fig.axes] == [f"{o} rate by stiffness (simulated)" for o in st.OUTCOMES]

    def test_final_displacement_by_k(self, model):
        from tea_cosim.motion import generate

        k = np.geomspace(model.k1, model.k2, 4)
        fig = drawn(figures.final_displacement_by_k(model, k, ["probabilistic", "z"]))
        ends = [generate(model, ki, "z").final_displacement[2] for ki in k]
        np.testing.assert_allclose(line_data(fig.axes[2])[1], ends)   # Z alone never turns: all zero
        assert np.allclose(ends, 0.0)

    def test_sensitivity_success_one_panel_per_factor(self):
        rows = []
        for factor, values in (("baseline", [np.nan]), ("grip_force", [6.0, 16.0]), ("step", [0.02])):
            for v in values:
                for s in ("probabilistic", "z"):
                    rows.append({"factor": factor, "value": v, "strategy": s, "outcome": "success", "rate": 0.5,
                                 "ci_low": 0.3, "ci_high": 0.7})
        fig = drawn(figures.sensitivity_success(pd.DataFrame(rows)))
        assert [a.get_title() for a in fig.axes] == ["grip_force", "step"]
        with pytest.raises(InputError, match="no factor besides the baseline"):
            figures.sensitivity_success(pd.DataFrame(rows[:2]))
