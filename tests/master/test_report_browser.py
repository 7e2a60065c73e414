"""The HTML reports rendered in a real browser (headless Chromium, Debian's ``chromium``; ``.ci/run``
installs it): every page loads without a script error, every image it shows loads, and no figure
is blank. A screenshot of each page is kept in the test's temporary folder (pytest keeps the last
three runs' folders) and its path printed, to look at."""
import json
import re
import shutil

import numpy as np
import pytest

from tests.browser import CHROMIUM, render
from tests.browser import not_blank as _not_blank
from tests.helpers import CASE, short_line

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs it)")


def _run(out, **changes):
    from master.results import write_results
    from models.coupling.monolithic import MonolithicSolver
    preset = short_line(spans=5, **{**CASE, "simulation.duration": 1.4, "simulation.start_position": 10.0, **changes})
    write_results(MonolithicSolver(preset).run(), out)
    return out


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    from master.report import write_report
    out = _run(tmp_path_factory.mktemp("report") / "run")
    write_report(out, span=3)
    return out


def test_the_run_report_renders_with_every_figure(run_folder, tmp_path):
    seen, shot = render(run_folder / "report.html", tmp_path)
    assert seen["errors"] == [] and seen["broken"] == []
    page = (run_folder / "report.html").read_text(encoding="utf-8")
    images = re.findall(r"src='([^']+\.png)'", page)
    assert seen["images"] == len(images) == 9
    for rel in images:
        assert _not_blank(run_folder / rel), rel
    summary = json.loads((run_folder / "summary.json").read_text())
    block = summary["acceptance"][0]
    heading = {"pass": "passes", "fails": "FAILS", "not assessed": "not assessed"}[block["verdict"]]
    assert "Acceptance" in page and f">{heading}</span>" in page
    assert block["verdict"] == "not assessed"                   # 60-127 m: 1.1 spans, too short for a verdict
    assert "a verdict needs 2 spans" in page
    assert f"the largest contact force, {summary['contact_force']['max']:.1f} N" in page
    assert shot.stat().st_size > 50_000 and _not_blank(shot)


def test_the_validation_page_renders_with_its_figures(run_folder, tmp_path):
    from master import en50318
    from master.report import write_validation_report
    summary = json.loads((run_folder / "summary.json").read_text())
    out = tmp_path / "validation"
    shutil.copytree(run_folder, out / "250")
    page = write_validation_report(out, {250: {"rows": en50318.check(summary, 250)}})
    seen, shot = render(page, tmp_path)
    assert seen["errors"] == [] and seen["broken"] == [] and seen["images"] == 1
    assert _not_blank(shot)


def test_the_probe_sees_a_missing_image_and_a_script_error(run_folder, tmp_path):
    """The check can fail: a page with a missing figure and a failing script is caught."""
    bad = run_folder / "broken.html"
    bad.write_text("<!doctype html><html><head><title>x</title></head><body><img src='figures/none.png'>"
                   "<script>undefined_function()</script></body></html>", encoding="utf-8")
    seen, _ = render(bad, tmp_path)
    bad.unlink()
    assert seen["broken"] == ["figures/none.png"]
    assert any("undefined_function" in e for e in seen["errors"])
    assert np.isfinite(seen["images"])


def test_the_comparison_page_renders_and_states_the_differences(run_folder, tmp_path):
    from master.cli import main
    other = _run(tmp_path / "spring", **{"simulation.dropper_model": "spring"})
    faster = _run(tmp_path / "faster", **{"simulation.speed_kmh": 320.0})
    assert main(["compare", str(run_folder), str(other), str(faster), "--out", str(tmp_path / "cmp")]) == 0
    page = tmp_path / "cmp" / "compare.html"
    seen, shot = render(page, tmp_path)
    assert seen["errors"] == [] and seen["broken"] == [] and seen["images"] == 2
    text = page.read_text(encoding="utf-8")
    first, third = (json.loads((f / "summary.json").read_text())["contact_force"]["mean"] for f in (run_folder, faster))
    assert f"{third:.1f}, {third - first:+.1f}" in text          # the third run's mean and its difference
    for png in (tmp_path / "cmp" / "figures").glob("*.png"):
        assert _not_blank(png), png
    assert _not_blank(shot)


def test_a_comparison_needs_two_results_folders_and_keeps_a_users_folder(run_folder, tmp_path, capsys):
    from master.cli import main
    assert main(["compare", str(run_folder), "--out", str(tmp_path / "cmp")]) == 2
    assert "give two results folders" in capsys.readouterr().err
    assert main(["compare", str(run_folder), str(tmp_path / "nothing"), "--out", str(tmp_path / "cmp")]) == 2
    assert "is not a results folder" in capsys.readouterr().err
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main(["compare", str(run_folder), str(run_folder), "--out", str(mine)]) == 2
    assert (mine / "notes.txt").read_text() == "keep" and not (mine / "compare.html").exists()


def test_the_sweep_report_draws_each_statistic_against_each_swept_parameter(tmp_path):
    import csv

    from master.results import ResultsFolder
    from master.sweep.report import write_sweep_report
    from master.sweep.table import summary_row
    folder = tmp_path / "sweep"
    rows = []
    for dropper in ("rod", "spring"):
        for speed in (280.0, 300.0, 320.0):
            key = f"{dropper}_{speed:g}"
            out = _run(folder / "cases" / key, **{"simulation.dropper_model": dropper, "simulation.speed_kmh": speed})
            rows.append({"case": key, "status": "ok", "preset": "en50318-2002", "dropper_model": dropper,
                         "speed_kmh": repr(speed), "results": f"cases/{key}",
                         **summary_row(ResultsFolder.load(out).summary)})
    rows.append({"case": "broken", "status": "failed", "preset": "en50318-2002", "dropper_model": "beam",
                 "speed_kmh": "300.0", "error": "ParameterError: something"})
    with open(folder / "summary.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), restval="")
        writer.writeheader()
        writer.writerows(rows)
    page = write_sweep_report(folder)
    seen, shot = render(page, tmp_path)
    assert seen["errors"] == [] and seen["broken"] == [] and seen["images"] == 2    # against dropper, speed
    text = page.read_text(encoding="utf-8")
    assert "6 of 7 cases done" in text and "ParameterError: something" in text
    for png in (folder / "figures").glob("*.png"):
        assert _not_blank(png), png
    assert _not_blank(shot)
