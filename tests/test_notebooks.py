"""Every study notebook runs under papermill with small parameters, and none is stored with outputs."""

import json
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"

#: Small parameters that keep each notebook to a few seconds.
FAST_PARAMETERS = {
    "00_plant.ipynb": {"map_points": 4, "rotations": [0.0, 0.8, 1.6], "stiffnesses": [100.0, 800.0]},
    "01_stiffness_measurement.ipynb": {"n_branches": 12, "averaging_times": [0.2, 1.0, 3.0],
                                       "noise_scales": [0.0, 1.0, 4.0], "repeats": 6},
    "02_motion_time_fit.ipynb": {"n_bootstrap": 20},
    "03_probabilistic_combination.ipynb": {"n_bootstrap": 50, "regularizers": [1e-3, 1.0]},
    "04_plucking_experiment.ipynb": {"n_monte_carlo": 24, "n_workers": 0, "sensitivity_leaves": 3,
                                     "sensitivity_levels": {"sensor_noise": [0.0, 3.0], "grip_force": [6.0],
                                                            "teacher_variability": [2.0], "step": [0.02]}},
    "05_calibration.ipynb": {"n_measure": 8, "n_mechanisms": 4, "robust_seeds": [1], "conflict_values": [1.0, 0.5],
                             "n_synthetic": 10},
    "06_claims.ipynb": {"n_teachings": 2, "n_leaves": 2, "n_low": 3, "n_high": 3, "n_heldout": 2, "n_workers": 0,
                        "cv_seeds": [0], "cv_grid": "fast", "grid_teachings": 1},
}


def notebooks():
    return sorted(p.name for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def test_every_notebook_has_fast_parameters():
    assert notebooks(), "no notebooks found"
    assert set(notebooks()) <= set(FAST_PARAMETERS)


@pytest.mark.parametrize("name", notebooks())
def test_notebook_is_stored_without_outputs(name):
    nb = json.loads((NOTEBOOKS / name).read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in code)
    assert any("parameters" in c.get("metadata", {}).get("tags", []) for c in code), "no parameters cell"


@pytest.mark.parametrize("name", notebooks())
def test_notebook_runs(name, tmp_path):
    papermill = pytest.importorskip("papermill")
    papermill.execute_notebook(
        str(NOTEBOOKS / name), str(tmp_path / name), parameters=FAST_PARAMETERS.get(name, {}),
        kernel_name="python3", progress_bar=False, cwd=str(NOTEBOOKS),
    )
