"""The report: claim records for summary.json, the index page (rendered in headless Chromium), the README table."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tea_cosim.claims import CLAIMS, across_teachings
from tea_cosim.errors import InputError
from tea_cosim.report import (README_MARKERS, claim_records, index_html, readme_findings_table, readme_table_agrees,
                              write_report)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ROOT = Path(__file__).resolve().parents[1]


def _summary_frame(verdict_of):
    import pandas as pd

    rows = []
    for c in CLAIMS:
        v = verdict_of(c.id)
        rows += [{"seed": i, "setting": "chosen", "claim": c.id, "verdict": v, "effect": 0.1 * i, "low": np.nan,
                  "high": np.nan, "detail": ""} for i in range(20)]
    return across_teachings(pd.DataFrame(rows))


def _cycle(claim_id):
    return ("holds", "contradicted", "undecided")[[c.id for c in CLAIMS].index(claim_id) % 3]


@pytest.fixture()
def study_summary():
    records = claim_records(_summary_frame(_cycle))
    return {"fast": True, "simulated": True, "claims_study": {"claims": records, "setting": "chosen",
                                                              "n_teachings": 20, "n_leaves": 20}}


def test_claim_records_hold_what_summary_json_promises():
    records = claim_records(_summary_frame(_cycle))
    assert [r["id"] for r in records] == [c.id for c in CLAIMS]
    for r in records:
        assert {"id", "statement", "source", "verdict", "holds_fraction"} <= set(r)
        assert r["n_teachings"] == 20 and r["verdict"] == ("undecided" if r["holds"] == 0 and
                                                             _cycle(r["id"]) == "undecided" else r["verdict"])
        json.dumps(r)
    held = [r for r in records if _cycle(r["id"]) == "holds"]
    assert all(r["verdict"] == "holds" and r["holds_fraction"] == 1.0 for r in held)
    with pytest.raises(InputError, match="Parameter `setting`"):
        claim_records(_summary_frame(_cycle), "other")


def test_write_report_puts_the_claims_into_the_summary_and_the_page(tmp_path, study_summary):
    page = write_report(tmp_path, study_summary, [])
    assert [c["id"] for c in study_summary["claims"]] == [c.id for c in CLAIMS]
    text = page.read_text()
    assert text.count("<tr id='claim-") == len(CLAIMS)
    assert "holds in x of n teachings" in text and "simulated" in text


def test_the_page_says_so_when_no_claims_were_computed(tmp_path):
    summary = {"fast": True}
    text = write_report(tmp_path, summary, []).read_text()
    assert summary["claims"] == [] and "No claims were computed" in text


def test_readme_table_is_rendered_from_the_summary(study_summary):
    table = readme_findings_table(study_summary)
    assert table.splitlines()[0] == README_MARKERS[0] and table.splitlines()[-1] == README_MARKERS[1]
    assert len(table.splitlines()) == len(CLAIMS) + 4
    readme = f"# title\n\nintro\n\n{table}\n\nmore\n"
    assert readme_table_agrees(readme, study_summary) is True
    assert readme_table_agrees(readme.replace("| holds |", "| contradicted |", 1), study_summary) is False
    assert readme_table_agrees("# no table here", study_summary) is None


def test_readme_agrees_with_the_studys_summary():
    summary_path = ROOT / "results" / "summary.json"
    readme = (ROOT / "README.md").read_text()
    if not summary_path.is_file() or README_MARKERS[0] not in readme:
        pytest.skip("no results/summary.json or no generated table in the README yet (make study writes it)")
    assert readme_table_agrees(readme, json.loads(summary_path.read_text())), \
        "README findings differ from results/summary.json: paste tea_cosim.report.readme_findings_table(summary)"


def _figures(tmp_path):
    """Two tiny PNG figures, in the layout the study writes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (tmp_path / "figures").mkdir()
    rel = []
    for i in range(2):
        fig, ax = plt.subplots(figsize=(2, 1.5))
        ax.plot([0, 1], [0, i])
        fig.savefig(tmp_path / "figures" / f"02_motion_time_fit_fig{i:02d}.png")
        plt.close(fig)
        rel.append((f"figures/02_motion_time_fit_fig{i:02d}.png", None))
    return [("02_motion_time_fit.ipynb", "02_motion_time_fit.html", rel)]


def _chromium(tmp_path, *args):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(CHROMIUM is None and os.environ.get("CI") != "true",
                    reason="Chromium is not installed (make test installs it)")
def test_the_claims_table_is_rendered_in_headless_chromium(tmp_path, study_summary):
    assert CHROMIUM, "make test installs Debian's chromium; it is missing"
    from matplotlib.image import imread

    entries = _figures(tmp_path)
    page = write_report(tmp_path, study_summary, entries)
    # the DOM: one table row per claim, and every figure (headline and notebook copies) loaded
    dom = _chromium(tmp_path, "--dump-dom", page.as_uri()).stdout
    assert len(re.findall(r"<tr id=\"claim-", dom)) == len(CLAIMS), dom[:500]
    assert re.search(r'data-figures-total="2"', dom) and re.search(r'data-figures-loaded="2"', dom)
    # the pixels: the verdict cells are painted in their three colours, on rows of their own
    shot = tmp_path / "page.png"
    _chromium(tmp_path, f"--screenshot={shot}", "--window-size=1280,2400", page.as_uri())
    image = (imread(shot)[..., :3] * 255).round().astype(int)
    colours = {"holds": (0xC8, 0xF0, 0xC8), "contradicted": (0xF6, 0xC4, 0xC4), "undecided": (0xF4, 0xEC, 0xB8)}
    rows_with = {}
    for name, rgb in colours.items():
        hit = np.all(np.abs(image - np.array(rgb)) <= 2, axis=-1)
        rows_with[name] = set(np.flatnonzero(hit.sum(axis=1) > 20))
        assert rows_with[name], f"no {name} cell painted"
    assert not rows_with["holds"] & rows_with["contradicted"], "two verdicts share a pixel row: the table is broken"
    # and each verdict's band of rows appears once per claim with that verdict
    for name in colours:
        rows = sorted(rows_with[name])
        bands = 1 + sum(1 for a, b in zip(rows, rows[1:]) if b > a + 1)
        assert bands == sum(1 for c in study_summary["claims"] if c["verdict"] == name), name


def test_index_html_lists_every_notebook_and_headline_figure(tmp_path, study_summary):
    entries = _figures(tmp_path)
    text = index_html(study_summary, entries)
    assert "Paper, Fig. 5:" in text and "02_motion_time_fit.html" in text
