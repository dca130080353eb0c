"""The tea-cosim command line: subcommands, outputs and exit codes a shell user relies on."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from tea_cosim.cli import build_parser, main
from tea_cosim.demos import read_csv
from tea_cosim.pipeline import EXAMPLE_DATA


def run(*argv):
    return subprocess.run([sys.executable, "-m", "tea_cosim.cli", *argv], capture_output=True, text=True)


def test_fmu_check_passes_on_the_committed_fmu(capsys):
    assert main(["fmu", "check"]) == 0
    assert "matches its Modelica sources" in capsys.readouterr().out


def test_measure_k(capsys):
    assert main(["measure-k", "--k", "300", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "measured k =" in out and "true 297.0 N/m" in out


def test_generate_writes_waypoints_a_real_arm_could_follow(tmp_path, capsys):
    out = tmp_path / "motion.csv"
    assert main(["generate", "--k", "320", "--strategy", "probabilistic", "--out", str(out)]) == 0
    demo = read_csv(out)
    assert demo.stiffness == 320.0 and demo.motion_time >= 10
    assert f"T = {demo.motion_time} steps" in capsys.readouterr().out


def test_learn_from_the_shipped_example_data(tmp_path, capsys):
    assert main(["learn", str(EXAMPLE_DATA), "--k", "100", "--k", "500", "--out-dir", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "4 low" in out and "4 high" in out and "motion time law" in out
    written = sorted(p.name for p in (tmp_path / "m").iterdir())
    assert written == ["motion_probabilistic_k100.csv", "motion_probabilistic_k500.csv"]


def test_generate_from_a_users_folder(tmp_path):
    out = tmp_path / "m.csv"
    assert main(["generate", "--k", "200", "--demos", str(EXAMPLE_DATA), "--out", str(out), "--strategy",
                 "non_probabilistic"]) == 0
    assert read_csv(out).metadata["strategy"] == "non_probabilistic"


@pytest.mark.parametrize("argv, message", [
    (["generate", "--k", "-3", "--out", "x.csv"], "argument --k: must be a finite number > 0, got -3"),
    (["generate", "--k", "nan", "--out", "x.csv"], "argument --k: must be a finite number > 0"),
    (["generate", "--k", "300", "--strategy", "spin", "--out", "x.csv"], "invalid choice: 'spin'"),
    (["experiment", "--trials", "0"], "argument --trials: must be >= 1, got 0"),
    (["fly"], "invalid choice: 'fly'"),
    ([], "the following arguments are required: command"),
])
def test_usage_errors_exit_2(argv, message):
    proc = run(*argv)
    assert proc.returncode == 2
    assert message in proc.stderr


def test_tea_cosim_errors_exit_1_with_one_line(tmp_path):
    proc = run("learn", str(tmp_path / "missing"))
    assert proc.returncode == 1
    assert proc.stderr.startswith("tea-cosim: error: ") and "Traceback" not in proc.stderr
    proc = run("fmu", "check", "--fmu", str(tmp_path / "none.fmu"))
    assert proc.returncode == 1 and "FMU missing" in proc.stderr


def test_every_subcommand_has_help_with_an_example():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        if name == "fmu":
            inner = next(a for a in p._actions if a.dest == "fmu_command")
            helps = [q.format_help() for q in inner.choices.values()]
        else:
            helps = [p.format_help()]
        assert all("example" in h for h in helps), name


def test_the_shipped_example_data_is_what_write_example_data_makes(tmp_path):
    from tea_cosim.pipeline import write_example_data

    made = write_example_data(tmp_path)
    shipped = sorted(EXAMPLE_DATA.glob("*.csv"))
    assert sorted(p.name for p in made) == [p.name for p in shipped]
    for p in made:
        assert read_csv(p) == read_csv(EXAMPLE_DATA / p.name)


def test_experiment_prints_counts_and_writes_its_table(tmp_path, capsys):
    out = tmp_path / "runs" / "trials.csv"
    assert main(["experiment", "--trials", "2", "--seed", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "probabilistic" in text and "success" in text
    assert out.is_file() and out.with_suffix(".json").is_file()


def test_experiment_with_a_scheduler_that_does_not_answer():
    proc = run("experiment", "--trials", "1", "--scheduler", "tcp://127.0.0.1:9")
    assert proc.returncode == 1
    assert "no Dask scheduler answered at tcp://127.0.0.1:9" in proc.stderr


# ------------------------------------------------------------------------------- outputs that must not lose data
def test_study_refuses_a_users_folder_and_a_file(tmp_path):
    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    (mine / "notes.txt").write_text("keep me\n")
    (mine / "sub" / "data.csv").write_text("1,2\n")
    proc = run("study", "--fast", "1", "--no-benchmarks", "--out", str(mine))
    assert proc.returncode == 1 and "holds files that no study wrote" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert (mine / "notes.txt").read_text() == "keep me\n" and (mine / "sub" / "data.csv").is_file()
    a_file = tmp_path / "results.txt"
    a_file.write_text("also mine\n")
    proc = run("study", "--out", str(a_file))
    assert proc.returncode == 1 and "exists and is not a folder" in proc.stderr
    assert a_file.read_text() == "also mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "results.txt"]


def test_experiment_into_its_own_sidecar_name_fails_before_any_trial(tmp_path):
    start = time.perf_counter()
    proc = run("experiment", "--trials", "50", "--out", str(tmp_path / "trials.json"))
    assert proc.returncode == 1 and "ends in .json, the name of the run's own sidecar" in proc.stderr
    assert time.perf_counter() - start < 30 and proc.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_experiment_into_an_unwritable_place_fails_before_any_trial_and_leaves_no_sidecar(tmp_path):
    (tmp_path / "blocker").write_text("a file, not a folder\n")
    proc = run("experiment", "--trials", "50", "--out", str(tmp_path / "blocker" / "trials.csv"))
    assert proc.returncode == 1 and "Parameter `path`: cannot create the folder" in proc.stderr
    assert proc.stdout == "" and sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


@pytest.mark.parametrize("address, message", [
    ("bogus://x:1", "unknown scheme 'bogus'"),
    ("tcp://", "expected 'HOST:PORT' after tcp://"),
])
def test_experiment_with_a_malformed_scheduler_address_gives_one_line(address, message):
    proc = run("experiment", "--trials", "1", "--scheduler", address)
    assert proc.returncode == 1 and message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_experiment_with_a_server_that_never_answers_does_not_hang():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(4)  # the kernel accepts connections on our behalf; nobody ever answers them
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "tea_cosim.cli", "experiment", "--trials", "1", "--scheduler",
                               f"tcp://127.0.0.1:{server.getsockname()[1]}"], capture_output=True, text=True,
                              timeout=120)
    assert proc.returncode == 1 and "no Dask scheduler answered" in proc.stderr
    assert time.perf_counter() - start < 60


@pytest.mark.parametrize("workers", ["0", "2"])
def test_sigterm_to_an_experiment_leaves_no_plant_folder(tmp_path, workers):
    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-m", "tea_cosim.cli", "experiment", "--trials", "500", "--workers",
                             workers], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        want = max(1, int(workers))  # the serial run's plant, or one per worker
        deadline = time.monotonic() + 90
        while len(list(tmp_path.rglob("tea_plant_*"))) < want and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(list(tmp_path.rglob("tea_plant_*"))) >= want, f"no plants: {proc.poll()}, {os.listdir(tmp_path)}"
        time.sleep(1.0)  # trials under way
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143 and err.strip().endswith("tea-cosim: terminated")
    assert not list(tmp_path.rglob("tea_plant_*"))
