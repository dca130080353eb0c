"""The tea-cosim command line: subcommands, outputs and exit codes a shell user relies on."""

import subprocess
import sys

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
