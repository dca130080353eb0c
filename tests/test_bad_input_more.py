"""More of a user's mistakes: inputs that used to destroy data, hang, or give a wrong result in silence.

Each test checks the clear error (``pytest.raises(..., match=...)``) or what is left on disk afterwards.
"""

import fcntl
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings

import nbformat
import numpy as np
import pandas as pd
import pytest

from tea_cosim import experiment as ex
from tea_cosim._validation import as_generator
from tea_cosim.cli import main
from tea_cosim.demos import ImplausibleUnitWarning, MAX_LENGTH_RATIO, Demonstration, load_folder, read_csv, write_csv
from tea_cosim.errors import InputError, SolverError, TeaCosimError
from tea_cosim.motion import generate
from tea_cosim.pipeline import EXAMPLE_DATA, learn, load_demonstrations
from tea_cosim.population import LeafPopulation
from tea_cosim.stiffness import MAX_AVERAGING_TIME_S, StiffnessProcedure
from tea_cosim.study import LOCK_SUFFIX, STUDY_MARKER, run_study
from tea_cosim.timing import MAX_MOTION_STEPS, PAPER_LAW, ExtrapolationWarning, TimingModel, fit_all

QUIET = dict(benchmarks=False, log=lambda s: None)


def tree(folder):
    """Every path under ``folder``, relative, sorted (hidden ones included)."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


@pytest.fixture
def tiny_notebook(tmp_path):
    path = tmp_path / "nb" / "00_tiny.ipynb"
    path.parent.mkdir()
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("x = 1")]
    nbformat.write(nb, str(path))
    return path


@pytest.fixture
def user_folder(tmp_path):
    folder = tmp_path / "mine"
    (folder / "sub").mkdir(parents=True)
    (folder / "notes.txt").write_text("my notes\n")
    (folder / "sub" / "data.csv").write_text("1,2,3\n")
    return folder


# ---------------------------------------------------------------------------------------- study output folder
def test_study_refuses_a_folder_it_did_not_write_and_deletes_nothing(user_folder, tiny_notebook):
    with pytest.raises(TeaCosimError, match=r"Parameter `out_dir`: .*mine holds files that no study wrote"):
        run_study(out_dir=user_folder, notebooks=[tiny_notebook], **QUIET)
    assert tree(user_folder) == ["notes.txt", "sub", "sub/data.csv"]
    assert (user_folder / "notes.txt").read_text() == "my notes\n"
    assert sorted(p.name for p in user_folder.parent.iterdir()) == ["mine", "nb"]  # no staging, no lock


def test_study_refuses_a_file_given_as_its_folder(tmp_path, tiny_notebook):
    target = tmp_path / "results"
    target.write_text("precious\n")
    with pytest.raises(TeaCosimError, match=r"Parameter `out_dir`: .*results exists and is not a folder"):
        run_study(out_dir=target, notebooks=[tiny_notebook], **QUIET)
    assert target.read_text() == "precious\n"


def test_study_refuses_a_symbolic_link_as_its_folder(tmp_path, user_folder, tiny_notebook):
    link = tmp_path / "results"
    link.symlink_to(user_folder, target_is_directory=True)
    with pytest.raises(TeaCosimError, match="exists and is not a folder"):
        run_study(out_dir=link, notebooks=[tiny_notebook], **QUIET)
    assert tree(user_folder) == ["notes.txt", "sub", "sub/data.csv"]


def test_study_writes_into_an_empty_folder_and_replaces_only_its_own(tmp_path, tiny_notebook):
    out = tmp_path / "results"
    out.mkdir()
    run_study(out_dir=out, notebooks=[tiny_notebook], **QUIET)
    assert (out / STUDY_MARKER).is_file() and (out / "summary.json").is_file()
    (out / "summary.json").write_text("{}")  # a study's folder is the study's: the next run replaces it
    run_study(out_dir=out, notebooks=[tiny_notebook], **QUIET)
    assert (out / "summary.json").read_text() != "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nb", "results"]  # no staging, lock or previous left


def test_a_second_study_into_a_locked_folder_refuses_at_once(tmp_path, tiny_notebook):
    out = tmp_path / "results"
    lock = tmp_path / f".results{LOCK_SUFFIX}"
    with open(lock, "w") as held:  # what a running study holds
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        start = time.perf_counter()
        with pytest.raises(TeaCosimError, match=r"another study is writing into .*results"):
            run_study(out_dir=out, notebooks=[tiny_notebook], **QUIET)
        assert time.perf_counter() - start < 5
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_a_failed_study_leaves_neither_staging_nor_lock(tmp_path, tiny_notebook):
    bad = tiny_notebook.parent / "01_broken.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("raise RuntimeError('boom')")]
    nbformat.write(nb, str(bad))
    with pytest.raises(TeaCosimError, match="notebook 01_broken.ipynb failed"):
        run_study(out_dir=tmp_path / "results", notebooks=[tiny_notebook, bad], **QUIET)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nb"]


def test_sigterm_during_a_study_leaves_no_staging_kernel_file_or_plant_folder(tmp_path):
    slow = tmp_path / "00_slow.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("from tea_cosim.plant import Plant\nplant = Plant()\n"
                                          "import time\ntime.sleep(120)")]
    nbformat.write(nb, str(slow))
    work, temp = tmp_path / "work", tmp_path / "temp"
    work.mkdir()
    temp.mkdir()
    code = (f"from tea_cosim.study import run_study\n"
            f"run_study(out_dir={str(work / 'results')!r}, notebooks=[{str(slow)!r}], benchmarks=False)")
    env = dict(os.environ, TMPDIR=str(temp), JUPYTER_RUNTIME_DIR=str(temp / "runtime"))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.rglob("tea_plant_*")) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert list(tmp_path.rglob("tea_plant_*")), "the notebook never opened its plant"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0 and "Terminated" in err
    assert tree(work) == []
    assert not list(tmp_path.rglob("tea_plant_*")) and not list(temp.rglob("*.json"))


# -------------------------------------------------------------------------------------------- results files
@pytest.fixture
def tiny_table():
    return pd.DataFrame({"strategy": ["z"], "outcome": ["success"]})


def test_results_named_json_would_overwrite_their_own_sidecar(tmp_path, tiny_table):
    with pytest.raises(InputError, match=r"Parameter `path`: .*trials.json' ends in .json"):
        ex.write_results(tiny_table, tmp_path / "trials.json")
    assert list(tmp_path.iterdir()) == []


def test_results_path_that_is_a_folder_is_refused(tmp_path):
    with pytest.raises(InputError, match="is a folder; give a file name"):
        ex.check_results_path(tmp_path)


def test_results_under_a_file_are_refused_before_anything_is_written(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    with pytest.raises(InputError, match="Parameter `path`: cannot create the folder"):
        ex.check_results_path(blocker / "runs" / "trials.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


def test_results_check_creates_the_folder_and_leaves_no_probe(tmp_path):
    path = ex.check_results_path(tmp_path / "runs" / "trials.csv")
    assert path.parent.is_dir() and list(path.parent.iterdir()) == []


# ---------------------------------------------------------------------------------------------- scheduler
@pytest.fixture
def silent_server():
    """A TCP server on 127.0.0.1 that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def serve():
        while True:
            try:
                held.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=serve, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in held:
        conn.close()


def test_a_server_that_does_not_speak_dask_fails_within_the_timeout(silent_server):
    start = time.perf_counter()
    with pytest.raises(TeaCosimError, match=rf"no Dask scheduler answered at {silent_server} within 1 s"):
        ex.make_client(silent_server, timeout=1)
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize("address, match", [
    ("bogus://x:1", r"Parameter `address`: unknown scheme 'bogus'.*'tcp://'"),
    ("tcp://", r"Parameter `address`: expected 'HOST:PORT' after tcp://, got 'tcp://'"),
    ("tcp://localhost", r"expected 'HOST:PORT' after tcp://"),
    ("tcp://:8786", r"expected 'HOST:PORT' after tcp://"),
    ("tcp://localhost:99999", r"expected 'HOST:PORT' after tcp://"),
    ("tcp://localhost:port", r"expected 'HOST:PORT' after tcp://"),
])
def test_malformed_scheduler_addresses(address, match):
    with pytest.raises(InputError, match=match):
        ex.make_client(address, timeout=1)


# ------------------------------------------------------------------------------------------ learn, generate
def test_learn_refuses_two_stiffnesses_with_one_file_name(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["learn", str(EXAMPLE_DATA), "--k", "150", "--k", "150.0000000001", "--out-dir", str(out)]) == 1
    err = capsys.readouterr().err
    assert "Parameter `--k`: 150.0 and 150.0000000001 give the same file name motion_probabilistic_k150.csv" in err
    assert not out.exists()


def test_learn_refuses_the_same_stiffness_twice(tmp_path, capsys):
    assert main(["learn", str(EXAMPLE_DATA), "--k", "300", "--k", "300", "--out-dir", str(tmp_path)]) == 1
    assert "give the same file name motion_probabilistic_k300.csv" in capsys.readouterr().err


def test_learn_refuses_to_write_into_its_demonstration_folder(tmp_path, capsys):
    demos = tmp_path / "demos"
    demos.mkdir()
    for p in EXAMPLE_DATA.glob("*.csv"):
        (demos / p.name).write_bytes(p.read_bytes())
    before = tree(demos)
    assert main(["learn", str(demos), "--k", "300", "--out-dir", str(demos / ".")]) == 1
    err = capsys.readouterr().err
    assert "Parameter `--out-dir`: " in err and "is the demonstration folder" in err
    assert tree(demos) == before


@pytest.mark.parametrize("name", ["low_01_k45.csv", "new_motion.csv"])
def test_generate_refuses_to_write_into_its_demonstration_folder(tmp_path, capsys, name):
    demos = tmp_path / "demos"
    demos.mkdir()
    for p in EXAMPLE_DATA.glob("*.csv"):
        (demos / p.name).write_bytes(p.read_bytes())
    before = {p.name: p.read_bytes() for p in demos.iterdir()}
    assert main(["generate", "--k", "300", "--demos", str(demos), "--out", str(demos / name)]) == 1
    assert "Parameter `--out`" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in demos.iterdir()} == before


def test_learn_reports_and_records_an_extrapolated_motion(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["learn", str(EXAMPLE_DATA), "--k", "20", "--k", "300", "--out-dir", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "extrapolated" in next(s for s in lines if s.startswith("k = 20 N/m"))
    assert "extrapolated" not in next(s for s in lines if s.startswith("k = 300 N/m"))
    assert read_csv(out / "motion_probabilistic_k20.csv").metadata["extrapolated"] == "yes"
    assert read_csv(out / "motion_probabilistic_k300.csv").metadata["extrapolated"] == "no"


# ------------------------------------------------------------------------------------------------ T(k)
@pytest.fixture(scope="module")
def example_models():
    demos = load_demonstrations(EXAMPLE_DATA)
    return {family: learn(demos, n_bootstrap=0, random_state=0, timing_family=family)
            for family in ("logarithmic", "exponential")}


def test_a_law_giving_under_two_steps_is_refused_not_raised_to_two(example_models):
    model = example_models["logarithmic"]
    with pytest.raises(InputError, match=r"Parameter `k`: the logarithmic law gives T = -\d+\.\d+ steps at k = 0.5 "
                                         r"N/m, need >= 2 \(the law was fitted on k = \S+\.\.\S+ N/m\)"):
        with pytest.warns(ExtrapolationWarning):
            model.motion_time(0.5)
    with pytest.raises(InputError, match="need >= 2"):  # the strategy records extrapolation itself
        generate(model, 0.5)


def test_a_law_giving_millions_of_steps_is_refused(example_models):
    with pytest.raises(InputError, match=rf"gives T = \S+e\+\d+ steps at k = 10000 N/m, more than the "
                                         rf"{MAX_MOTION_STEPS} steps"), pytest.warns(ExtrapolationWarning):
        example_models["exponential"].motion_time(1e4)


def test_an_overflowing_law_is_an_input_error_not_an_overflow(example_models):
    with pytest.raises(InputError, match="gives T = inf steps at k = 1e"), pytest.warns(ExtrapolationWarning):
        example_models["exponential"].motion_time(1e6)


def test_predict_steps_takes_its_bound(example_models):
    law = TimingModel("linear", {"a": 1.0, "b": 0.0})
    assert law.predict_steps(50.0, max_steps=50) == 50
    with pytest.raises(InputError, match="more than the 49 steps"):
        law.predict_steps(50.0, max_steps=49)
    assert example_models["exponential"].motion_time(300.0) == example_models["exponential"].timing.predict_steps(300.0)


def test_fit_all_tolerates_one_family_that_does_not_converge(monkeypatch):
    import tea_cosim.timing as timing

    real = timing._robust_fit

    def exponential_fails(fam, name, *args):
        if name == "exponential":
            raise SolverError("timing fit `exponential`: least_squares did not converge (test)")
        return real(fam, name, *args)

    monkeypatch.setattr(timing, "_robust_fit", exponential_fails)
    k = np.linspace(50, 600, 20)
    fits = fit_all(k, PAPER_LAW.predict(k), n_bootstrap=0)
    assert [m.family for m in fits][0] == "binomial_power" and len(fits) == 4
    assert fits.failures == [("exponential", "timing fit `exponential`: least_squares did not converge (test)")]


def test_fit_all_fails_when_no_family_converges(monkeypatch):
    import tea_cosim.timing as timing

    def never(fam, name, *args):
        raise SolverError(f"timing fit `{name}`: did not converge (test)")

    monkeypatch.setattr(timing, "_robust_fit", never)
    k = np.linspace(50, 600, 20)
    with pytest.raises(SolverError, match="no motion-time law converged: linear: timing fit `linear`"):
        fit_all(k, PAPER_LAW.predict(k), n_bootstrap=0)


# ---------------------------------------------------------------------------------------- demonstration files
HEADER = "time_s,y_m,z_m,theta_x_rad\n"


def rows(n, y=0.001, z=0.002, theta=0.01):
    return "".join(f"{i / 10:.1f},{y * i / n},{z * i / n},{theta * i / n}\n" for i in range(n))


def test_two_conflicting_stiffness_lines_name_the_file_and_both_values(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("# stiffness_N_per_m: 300\n# operator: A\n# stiffness_N_per_m: 450\n" + HEADER + rows(5))
    with pytest.raises(InputError, match=r"d.csv': two different stiffness_N_per_m lines, 300.0 \(line 1\) "
                                         r"and 450.0 \(line 3\)"):
        read_csv(p)


def test_a_repeated_equal_stiffness_line_is_no_conflict(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("# stiffness_N_per_m: 300\n# stiffness_N_per_m: 300.0\n" + HEADER + rows(5))
    assert read_csv(p).stiffness == 300.0


def test_a_byte_order_mark_is_accepted(tmp_path):
    p = tmp_path / "d.csv"
    p.write_bytes(b"\xef\xbb\xbf" + ("# stiffness_N_per_m: 300\n" + HEADER + rows(5)).encode())
    assert read_csv(p).stiffness == 300.0


def test_a_byte_order_mark_before_the_header_is_accepted(tmp_path):
    write_csv(Demonstration.from_positions(np.zeros((4, 3)), 120.0), tmp_path / "a.csv")
    text = (tmp_path / "a.csv").read_text()
    (tmp_path / "a.csv").write_text("\ufeff" + text, encoding="utf-8")
    assert read_csv(tmp_path / "a.csv").motion_time == 4


def _folder_with_lengths(folder, lengths):
    folder.mkdir()
    for i, n in enumerate(lengths):
        demo = Demonstration.from_positions(np.linspace(0, 0.01, n)[:, None] * np.ones(3), 100.0 + 100 * i)
        write_csv(demo, folder / f"d{i:02d}.csv")
    return folder


def test_one_demonstration_far_longer_than_the_rest_is_refused_by_name(tmp_path):
    folder = _folder_with_lengths(tmp_path / "f", [50, 48, 5000, 52, 47])
    with pytest.raises(InputError, match=r"Parameter `directory`: '.*d02.csv' has 5000 samples, more than 10 "
                                         r"times the median 50"):
        load_folder(folder)


def test_demonstrations_of_ordinary_spread_are_accepted(tmp_path):
    lengths = [20, 50, int(MAX_LENGTH_RATIO * 40), 40]
    assert [d.motion_time for d in load_folder(_folder_with_lengths(tmp_path / "f", lengths))] == lengths


@pytest.mark.parametrize("column, kwargs, unit", [
    ("y_m", {"y": 12.0}, "millimetres"),
    ("z_m", {"z": 9.5}, "millimetres"),
    ("theta_x_rad", {"theta": 75.0}, "degrees"),
])
def test_values_that_look_like_millimetres_or_degrees_warn(tmp_path, column, kwargs, unit):
    p = tmp_path / "logged.csv"
    p.write_text("# stiffness_N_per_m: 300\n" + HEADER + rows(11, **kwargs))
    with pytest.warns(ImplausibleUnitWarning, match=rf"logged.csv', column {column}: .*are these {unit}\?"):
        read_csv(p)


def test_the_shipped_demonstrations_raise_no_unit_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ImplausibleUnitWarning)
        assert len(load_folder(EXAMPLE_DATA)) == 8


# ---------------------------------------------------------------------------------------- seeds, averaging
@pytest.mark.parametrize("call", [
    lambda: as_generator(-1),
    lambda: LeafPopulation().draw(1, random_state=-5),
    lambda: fit_all(np.linspace(50, 600, 6), np.linspace(20, 60, 6), n_bootstrap=10, random_state=-1),
    lambda: ex.leaf_streams(-1, 0),
])
def test_negative_seeds_are_input_errors(call):
    with pytest.raises(InputError, match=r"Parameter `(random_state|seed)`: .*>= 0, got -\d"):
        call()


def test_negative_seed_on_the_command_line_is_a_usage_error():
    proc = subprocess.run([sys.executable, "-m", "tea_cosim.cli", "measure-k", "--seed", "-1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "argument --seed: a seed must be a whole number >= 0, got -1" in proc.stderr


@pytest.mark.parametrize("averaging", [1e9, math.nextafter(MAX_AVERAGING_TIME_S, math.inf)])
def test_an_averaging_time_beyond_the_maximum_is_refused_before_any_allocation(averaging):
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"Parameter `averaging_time`: must be at most MAX_AVERAGING_TIME_S = 60 s"):
        StiffnessProcedure(averaging_time=averaging)
    assert time.perf_counter() - start < 1


def test_the_maximum_averaging_time_itself_is_accepted():
    assert StiffnessProcedure(averaging_time=MAX_AVERAGING_TIME_S).samples_per_window == 600


def test_an_absurd_sample_rate_is_refused():
    with pytest.raises(InputError, match="Parameter `sample_rate`: must be at most MAX_SAMPLE_RATE_HZ = 1000 Hz"):
        StiffnessProcedure(sample_rate=1e9)


def test_a_study_folder_from_before_the_marker_is_still_replaced_but_a_lookalike_is_not(tmp_path, tiny_notebook):
    old = tmp_path / "results"
    old.mkdir()
    (old / "summary.json").write_text('{"simulated": true, "notebooks": {}}')
    (old / "index.html").write_text("<html></html>")
    run_study(out_dir=old, notebooks=[tiny_notebook], **QUIET)
    assert (old / STUDY_MARKER).is_file()
    lookalike = tmp_path / "mine"
    lookalike.mkdir()
    (lookalike / "summary.json").write_text('{"my": "numbers"}')
    (lookalike / "index.html").write_text("<html>my page</html>")
    with pytest.raises(TeaCosimError, match="holds files that no study wrote"):
        run_study(out_dir=lookalike, notebooks=[tiny_notebook], **QUIET)
    assert (lookalike / "summary.json").read_text() == '{"my": "numbers"}'


@pytest.mark.parametrize("had_results", [False, True])
def test_a_table_that_fails_to_write_leaves_no_orphan_or_mismatched_sidecar(tmp_path, tiny_table, monkeypatch,
                                                                            had_results):
    import tea_cosim._atomic as atomic

    path = tmp_path / "trials.csv"
    if had_results:
        ex.write_results(tiny_table, path, metadata={"run": "old"})
    before = sorted((p.name, p.read_bytes()) for p in tmp_path.iterdir())
    real_fsync, calls = atomic.os.fsync, {"n": 0}

    def fsync_fails_for_the_table(fd):
        calls["n"] += 1
        if calls["n"] == 2:  # the sidecar went through; the table does not
            raise OSError("disk full")
        real_fsync(fd)

    monkeypatch.setattr(atomic.os, "fsync", fsync_fails_for_the_table)
    with pytest.raises(OSError, match="disk full"):
        ex.write_results(tiny_table, path, metadata={"run": "new"})
    assert sorted((p.name, p.read_bytes()) for p in tmp_path.iterdir()) == before
