"""The study runner: executed notebooks, figures, summary and an index page a browser shows in full."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tea_cosim.study import notebook_paths, run_study, summary_table, write_atomic

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    first = [p for p in notebook_paths() if p.name.startswith("00_")]
    summary = run_study(out_dir=out, fast=True, notebooks=first, benchmarks=False, log=lambda s: None)
    return out, summary


def test_study_writes_notebooks_pages_figures_and_summary(small_study):
    out, summary = small_study
    assert (out / "00_plant.ipynb").is_file() and (out / "00_plant.html").is_file()
    figures = summary["notebooks"]["00_plant.ipynb"]["figures"]
    assert figures and all((out / png).is_file() and (out / svg).is_file() for png, svg in figures)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["plant"]["vertical_pull_event"] == "pulledOut"
    assert on_disk["simulated"] is True
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "temporary files left behind"


def test_summary_table_puts_ours_beside_the_papers():
    lines = summary_table({"motion_time_law": {"chosen_law": "T = 1 k + 2", "paper_law": "T = 14.3 k^0.275 - 18.6"}})
    assert "T = 1 k + 2" in lines[1] and "14.3" in lines[1]


@pytest.mark.skipif(CHROMIUM is None and os.environ.get("CI") != "true",
                    reason="Chromium is not installed (make test installs it)")
def test_index_page_shows_every_figure_in_headless_chromium(small_study, tmp_path):
    assert CHROMIUM, "make test installs Debian's chromium; it is missing"
    out, summary = small_study
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
           (out / "index.html").as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout
    total = re.search(r'data-figures-total="(\d+)"', dom)
    loaded = re.search(r'data-figures-loaded="(\d+)"', dom)
    n_figures = sum(len(v["figures"]) for v in summary["notebooks"].values())
    assert total and loaded, dom[:500]
    assert int(total.group(1)) == n_figures > 0
    assert int(loaded.group(1)) == n_figures


def test_write_atomic_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "summary.json"
    write_atomic(target, "old")

    class Boom:
        def encode(self, _):
            raise RuntimeError("disk full")

    with pytest.raises(Exception):
        write_atomic(target, Boom())
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_parameters_pass_through_to_the_notebooks_that_declare_them(tmp_path):
    first = [p for p in notebook_paths() if p.name.startswith("00_")]
    summary = run_study(out_dir=tmp_path, fast=True, notebooks=first, benchmarks=False, log=lambda s: None,
                        parameters={"map_points": 3})
    assert summary["notebooks"]["00_plant.ipynb"]["parameters"]["map_points"] == 3


def test_a_parameter_no_notebook_declares_is_refused(tmp_path):
    from tea_cosim.errors import TeaCosimError

    first = [p for p in notebook_paths() if p.name.startswith("00_")]
    with pytest.raises(TeaCosimError, match=r"Parameter `parameters`: no notebook declares \['n_leafs'\]"):
        run_study(out_dir=tmp_path, notebooks=first, benchmarks=False, parameters={"n_leafs": 3})


def test_a_failed_run_leaves_the_previous_results_intact(small_study, tmp_path):
    import nbformat

    from tea_cosim.errors import TeaCosimError

    out, _ = small_study
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    stamp = (out / "summary.json").read_bytes()
    bad = tmp_path / "99_broken.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("raise RuntimeError('interrupted')")]
    nbformat.write(nb, str(bad))
    first = [p for p in notebook_paths() if p.name.startswith("00_")]
    with pytest.raises(TeaCosimError, match="notebook 99_broken.ipynb failed"):
        run_study(out_dir=out, fast=True, notebooks=first + [bad], benchmarks=False, log=lambda s: None)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before
    assert (out / "summary.json").read_bytes() == stamp
    assert not [p for p in out.parent.iterdir() if ".partial-" in p.name or ".previous-" in p.name]
